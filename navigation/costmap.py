"""Inflated costmaps in the style of ROS costmap_2d's inflation layer.

A :class:`Costmap` holds one uint8 cost per cell of an :class:`~navigation.grid.OccupancyGrid`,
in the same ``(row, col)`` order (row 0 is the largest y):

* ``LETHAL`` (254) on occupied cells (and on unknown cells when ``unknown_is_lethal``),
* ``INSCRIBED`` (253) where the distance to the nearest lethal cell is at most the inscribed
  radius (the robot's footprint would touch the obstacle),
* ``int((253 - 1) * exp(-cost_scaling_factor * (d - inscribed_radius)))`` out to
  ``inflation_radius``,
* 0 beyond.

Distances ``d`` are Euclidean, in metres, between cell centres (costmap_2d's cell distance),
computed with ``scipy.ndimage.distance_transform_edt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from navigation.grid import OCCUPIED, UNKNOWN, OccupancyGrid

LETHAL = 254
INSCRIBED = 253
FREE_SPACE = 0


@dataclass(frozen=True, kw_only=True)
class InflationParams:
    """Parameters of the inflation layer.

    Args:
        robot_radius: inscribed radius of the robot footprint, metres (TurtleBot: 0.18 m).
        inflation_radius: distance from an obstacle beyond which the cost is 0, metres
            (costmap_2d's default 0.55 m).
        cost_scaling_factor: exponential decay rate of the cost outside the inscribed radius,
            per metre (costmap_2d's default 10.0).
        unknown_is_lethal: treat unknown cells (-1) as obstacles (True, the safe default for
            planning on a finished map) or as free space (False).
    """

    robot_radius: float = 0.18
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0
    unknown_is_lethal: bool = True

    def __post_init__(self) -> None:
        if not self.robot_radius >= 0:
            raise ValueError(f"robot_radius: expected >= 0 m, got {self.robot_radius!r}")
        if not self.inflation_radius >= self.robot_radius:
            raise ValueError(f"inflation_radius: expected >= robot_radius ({self.robot_radius} m), got {self.inflation_radius!r}")
        if not self.cost_scaling_factor >= 0:
            raise ValueError(f"cost_scaling_factor: expected >= 0 per metre, got {self.cost_scaling_factor!r}")


@dataclass(frozen=True, eq=False)
class Costmap:
    """An inflated costmap over an occupancy grid.

    Args:
        grid: the occupancy grid (owns the world/cell conversions).
        cost: uint8 array (rows, cols), costmap_2d values (0 .. 254).
        distance: float array (rows, cols), metres from each cell centre to the nearest lethal
            cell centre (0 on lethal cells, ``inf`` when the map has no lethal cell).
        params: the inflation parameters used.
    """

    grid: OccupancyGrid
    cost: np.ndarray
    distance: np.ndarray
    params: InflationParams

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    def traversable(self) -> np.ndarray:
        """Boolean mask of cells the robot centre may occupy (cost below INSCRIBED)."""
        return self.cost < INSCRIBED

    def nearest_clear(self, x: float, y: float, *, clearance: float, radius: float) -> tuple[float, float] | None:
        """The cell centre nearest ``(x, y)``, within ``radius`` m, at least ``clearance`` m from
        the nearest lethal cell; ``(x, y)`` itself when its cell qualifies; None when none does."""
        g = self.grid
        r0, c0 = g.world_to_cell(x, y)
        if g.in_bounds(r0, c0) and self.distance[r0, c0] >= clearance:
            return (float(x), float(y))
        k = int(np.ceil(radius / g.resolution))
        rr, cc = np.mgrid[r0 - k:r0 + k + 1, c0 - k:c0 + k + 1]
        ok = g.in_bounds(rr, cc)
        rr, cc = rr[ok], cc[ok]
        good = self.distance[rr, cc] >= clearance
        if not good.any():
            return None
        wx, wy = g.cell_to_world(rr[good], cc[good])
        d = np.hypot(wx - x, wy - y)
        i = int(np.argmin(d))
        return (float(wx[i]), float(wy[i])) if d[i] <= radius else None

    def cost_at(self, x: float, y: float) -> int:
        """Cost at a world point ``(x, y)`` in the map frame; LETHAL outside the grid."""
        r, c = self.grid.world_to_cell(x, y)
        if not self.grid.in_bounds(r, c):
            return LETHAL
        return int(self.cost[r, c])


def lethal_mask(grid: OccupancyGrid, *, unknown_is_lethal: bool = True) -> np.ndarray:
    """Boolean mask of the cells that count as obstacles for inflation."""
    mask = grid.data == OCCUPIED
    if unknown_is_lethal:
        mask = mask | (grid.data == UNKNOWN)
    return mask


def inflation_costs(distance: np.ndarray, *, params: InflationParams) -> np.ndarray:
    """costmap_2d's cost from distance-to-obstacle (metres) as uint8, vectorised.

    ``distance == 0`` is LETHAL, ``<= robot_radius`` INSCRIBED, then the exponential decay out to
    ``inflation_radius`` (truncated to an integer as costmap_2d does), 0 beyond.
    """
    d = np.asarray(distance, dtype=float)
    cost = np.zeros(d.shape, dtype=np.uint8)
    eps = 1e-9  # cell distances are k * resolution: keep 3 * 0.05 <= 0.15 true in floating point
    inscribed = d <= params.robot_radius + eps
    band = ~inscribed & (d <= params.inflation_radius + eps)
    decay = (INSCRIBED - 1) * np.exp(-params.cost_scaling_factor * (d[band] - params.robot_radius))
    cost[band] = np.floor(decay).astype(np.uint8)
    cost[inscribed] = INSCRIBED
    cost[d == 0] = LETHAL
    return cost


def inflate(grid: OccupancyGrid, *, params: InflationParams = InflationParams()) -> Costmap:
    """Inflate the obstacles of ``grid`` into a :class:`Costmap` (see the module docstring)."""
    lethal = lethal_mask(grid, unknown_is_lethal=params.unknown_is_lethal)
    if lethal.any():
        distance = ndimage.distance_transform_edt(~lethal, sampling=grid.resolution)
    else:
        distance = np.full(grid.shape, np.inf)
    cost = inflation_costs(distance, params=params)
    cost.setflags(write=False)
    distance.setflags(write=False)
    return Costmap(grid=grid, cost=cost, distance=distance, params=params)
