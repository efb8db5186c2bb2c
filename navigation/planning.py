"""The planner interface and its result, after Nav2's ``nav2_core::GlobalPlanner``.

A planner is built on a :class:`~navigation.costmap.Costmap` and answers ``plan(start, goal)``
with a :class:`Path` or raises one of :mod:`navigation.errors` (``StartOccupied``,
``GoalOccupied``, ``NoPathFound``, ``PlanningTimedOut``). Poses are ``(x, y, yaw)`` in the map
frame, metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from navigation.grid import OccupancyGrid

Pose = tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Path:
    """A planned path.

    Args:
        poses: float array (N, 3) of ``(x, y, yaw)`` in the map frame, metres and radians, from
            the start pose to the last pose (within the goal tolerance).
        cost: the planner's cost of the path: metres travelled, each metre weighted by
            ``1 + cost_penalty * cost / 252`` of the costmap (and by the turn factor for
            lattice turns).
        expansions: nodes expanded by the search.
        planning_time_s: wall-clock seconds of the whole ``plan`` call (heuristic included).
        planner: the planner's name (``grid`` or ``lattice``).
        info: planner-specific figures (e.g. ``heuristic_time_s``, ``search_cost``).
    """

    poses: np.ndarray
    cost: float
    expansions: int
    planning_time_s: float
    planner: str
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def length(self) -> float:
        """Length of the polyline through the poses, metres."""
        if len(self) < 2:
            return 0.0
        return float(np.hypot(*np.diff(self.poses[:, :2], axis=0).T).sum())

    def to_dict(self) -> dict:
        return {
            "planner": self.planner,
            "poses": [[round(float(x), 4), round(float(y), 4), round(float(t), 4)] for x, y, t in self.poses],
            "cost": round(self.cost, 4),
            "length_m": round(self.length(), 4),
            "expansions": int(self.expansions),
            "planning_time_s": round(self.planning_time_s, 6),
            **{k: (round(v, 6) if isinstance(v, float) else v) for k, v in self.info.items()},
        }


@runtime_checkable
class Planner(Protocol):
    """Anything that plans from a start pose to a goal pose (map frame, metres, radians)."""

    def plan(self, start: Pose, goal: Pose) -> Path:
        """A path from ``start`` to ``goal``; raises a :class:`navigation.errors.PlanningError`."""
        ...


def world_to_pixel(grid: OccupancyGrid, x: float, y: float) -> tuple[float, float]:
    """World ``(x, y)`` to continuous local pixels ``(u, v)``: u along columns, v up the rows."""
    row, col = grid.world_to_grid_continuous(x, y)
    return float(col), float(grid.rows - row)


def pixel_to_world(grid: OccupancyGrid, u, v):
    """Inverse of :func:`world_to_pixel` (vectorised)."""
    return grid.grid_to_world_continuous(grid.rows - np.asarray(v, dtype=float), np.asarray(u, dtype=float))


def pixel_cell(grid: OccupancyGrid, u: float, v: float) -> tuple[int, int]:
    """The ``(row, col)`` cell containing local pixel point ``(u, v)``."""
    return grid.rows - 1 - int(math.floor(v)), int(math.floor(u))
