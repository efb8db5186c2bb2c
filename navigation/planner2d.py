"""Cost-aware 8-connected A* on a costmap, with line-of-sight smoothing (after NavFn / Smac 2D).

The robot centre may occupy cells whose cost is below ``INSCRIBED`` (253): never an unknown
cell (``NO_INFORMATION``, 255), which no path crosses and no start or goal lies on (Nav2's
``allow_unknown: false``). Moving from cell a to a neighbour b costs ``length * (w[a] + w[b]) /
2`` pixels, with ``w = 1 + cost_penalty * cost / 252``; a diagonal move needs both side cells
traversable (no corner cutting). The heuristic is the octile distance, admissible since ``w >=
1``. The path is then shortened by line of sight: a run of poses is replaced by a straight
segment when every cell the segment touches is traversable and the segment costs no more than
the run. Reported costs are in metres.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from navigation import _core
from navigation.costmap import INSCRIBED, NO_INFORMATION, Costmap
from navigation.errors import GoalOccupied, NoPathFound, PlanningTimedOut, StartOccupied
from navigation.planning import Path, Pose, pixel_cell, pixel_to_world, world_to_pixel
from robot_api.geometry import wrap_angle

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True, kw_only=True)
class GridPlannerParams:
    """Options of :class:`GridPlanner`.

    Args:
        cost_penalty: weight of the costmap cost: a metre through cost c costs
            ``1 + cost_penalty * c / 252`` (Nav2 Smac 2D's default 2.0).
        smooth: shorten the path by line of sight (never through inscribed or lethal cells).
        max_expansions: expansion budget; None means the number of cells.
        time_budget_s: wall-clock budget of the search, seconds.
    """

    cost_penalty: float = 2.0
    smooth: bool = True
    max_expansions: int | None = None
    time_budget_s: float = 2.0


def cell_weights(cost: np.ndarray, cost_penalty: float) -> np.ndarray:
    """Per-cell traversal weight ``1 + cost_penalty * cost / 252`` (flat float64; inf where not traversable)."""
    w = 1.0 + cost_penalty * cost.astype(np.float64).ravel() / 252.0
    w[cost.ravel() >= INSCRIBED] = np.inf
    return w


@numba.njit(cache=True)
def _astar8(w, rows, cols, start, goal, max_exp, time_budget):
    n = rows * cols
    g = np.empty(n, dtype=np.float64)
    parent = np.empty(n, dtype=np.int64)
    state = np.zeros(n, dtype=np.uint8)  # 0 new, 1 open, 2 closed
    keys = np.empty(1024, dtype=np.float64)
    vals = np.empty(1024, dtype=np.int64)
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    gr = goal // cols
    gc = goal % cols
    g[start] = 0.0
    parent[start] = -1
    state[start] = 1
    size = 0
    size = _core.heap_push(keys, vals, size, 0.0, start)
    t0 = _core.clock()
    expansions = 0
    status = _core.EXHAUSTED
    while size > 0:
        f, i, size = _core.heap_pop(keys, vals, size)
        if state[i] == 2:
            continue
        state[i] = 2
        if i == goal:
            status = _core.FOUND
            break
        expansions += 1
        if expansions > max_exp:
            status = _core.OUT_OF_EXPANSIONS
            break
        if (expansions & 4095) == 0 and _core.clock() - t0 > time_budget:
            status = _core.OUT_OF_TIME
            break
        r = i // cols
        c = i % cols
        gi = g[i]
        wi = w[i]
        for k in range(8):
            nr = r + dr[k]
            nc = c + dc[k]
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols:
                continue
            j = nr * cols + nc
            if state[j] == 2 or not np.isfinite(w[j]):
                continue
            if dr[k] != 0 and dc[k] != 0:
                if not np.isfinite(w[r * cols + nc]) or not np.isfinite(w[nr * cols + c]):
                    continue
                step = SQRT2
            else:
                step = 1.0
            ng = gi + step * 0.5 * (wi + w[j])
            if state[j] == 0 or ng < g[j]:
                g[j] = ng
                parent[j] = i
                state[j] = 1
                ar = abs(nr - gr)
                ac = abs(nc - gc)
                h = max(ar, ac) + (SQRT2 - 1.0) * min(ar, ac)
                if size == keys.shape[0]:
                    keys, vals = _core.heap_grow(keys, vals)
                size = _core.heap_push(keys, vals, size, ng + h, j)
    if status != _core.FOUND:
        return status, np.empty(0, dtype=np.int64), expansions, np.inf
    count = 0
    i = goal
    while i != -1:
        count += 1
        i = parent[i]
    out = np.empty(count, dtype=np.int64)
    i = goal
    for k in range(count - 1, -1, -1):
        out[k] = i
        i = parent[i]
    return status, out, expansions, g[goal]


@numba.njit(cache=True)
def segment_cost(w, rows, cols, u0, v0, u1, v1):
    """Cost in pixels of the straight segment: length times the mean weight, sampled <= 0.5 px."""
    length = math.hypot(u1 - u0, v1 - v0)
    m = max(1, int(math.ceil(length / 0.5)))
    total = 0.0
    for s in range(m + 1):
        t = s / m
        cu = int(math.floor(u0 + t * (u1 - u0)))
        cv = int(math.floor(v0 + t * (v1 - v0)))
        if cu < 0 or cv < 0 or cu >= cols or cv >= rows:
            return np.inf
        wc = w[(rows - 1 - cv) * cols + cu]
        total += wc * (0.5 if s == 0 or s == m else 1.0)
    return length * total / m


@numba.njit(cache=True)
def _shortcut(w, trav, rows, cols, us, vs):
    n = us.shape[0]
    cum = np.zeros(n, dtype=np.float64)
    for k in range(1, n):
        cum[k] = cum[k - 1] + segment_cost(w, rows, cols, us[k - 1], vs[k - 1], us[k], vs[k])
    keep = np.zeros(n, dtype=np.bool_)
    keep[0] = True
    keep[n - 1] = True
    i = 0
    while i < n - 1:
        best = i + 1
        for j in range(i + 2, n):
            if not _core.segment_free(trav, rows, cols, us[i], vs[i], us[j], vs[j]):
                break
            if segment_cost(w, rows, cols, us[i], vs[i], us[j], vs[j]) > cum[j] - cum[i] + 1e-9:
                break
            best = j
        keep[best] = True
        i = best
    return keep


class GridPlanner:
    """8-connected cost-aware A* on a :class:`Costmap` (implements :class:`navigation.planning.Planner`).

    Args:
        costmap: the inflated costmap; its grid gives the map frame.
        params: options (see :class:`GridPlannerParams`).
    """

    name = "grid"

    def __init__(self, costmap: Costmap, *, params: GridPlannerParams = GridPlannerParams()) -> None:
        self.costmap = costmap
        self.params = params
        self._w = cell_weights(costmap.cost, params.cost_penalty)
        self._trav = np.ascontiguousarray((costmap.cost < INSCRIBED).ravel().astype(np.uint8))

    def _cell_of(self, pose: Pose, error) -> tuple[int, float, float]:
        grid = self.costmap.grid
        u, v = world_to_pixel(grid, pose[0], pose[1])
        r, c = pixel_cell(grid, u, v)
        if not grid.in_bounds(r, c):
            raise error(f"({pose[0]:.3f}, {pose[1]:.3f}) is outside the map")
        if self.costmap.cost[r, c] == NO_INFORMATION:
            raise error(f"({pose[0]:.3f}, {pose[1]:.3f}) is on an unknown cell of the map (cost {NO_INFORMATION})")
        if self.costmap.cost[r, c] >= INSCRIBED:
            raise error(f"({pose[0]:.3f}, {pose[1]:.3f}) is on an obstacle or within the robot radius of one "
                        f"(cost {int(self.costmap.cost[r, c])})")
        return r * grid.cols + c, u, v

    def plan(self, start: Pose, goal: Pose) -> Path:
        """Plan from ``start`` to ``goal`` (map frame ``(x, y, yaw)``, metres, radians)."""
        t0 = time.perf_counter()
        grid = self.costmap.grid
        rows, cols = grid.shape
        s, su, sv = self._cell_of(start, StartOccupied)
        g, gu, gv = self._cell_of(goal, GoalOccupied)
        max_exp = self.params.max_expansions if self.params.max_expansions is not None else rows * cols
        status, cells, expansions, search_cost = _astar8(self._w, rows, cols, s, g, max_exp, self.params.time_budget_s)
        if status == _core.EXHAUSTED:
            raise NoPathFound(f"no path from ({start[0]:.3f}, {start[1]:.3f}) to ({goal[0]:.3f}, {goal[1]:.3f}) "
                              f"({expansions} cells expanded)")
        if status != _core.FOUND:
            what = f"{max_exp} expansions" if status == _core.OUT_OF_EXPANSIONS else f"{self.params.time_budget_s:g} s"
            raise PlanningTimedOut(f"grid search ran out of its budget ({what}) after {expansions} expansions")
        us = (cells % cols).astype(np.float64) + 0.5
        vs = (rows - 1 - cells // cols).astype(np.float64) + 0.5
        us[0], vs[0], us[-1], vs[-1] = su, sv, gu, gv
        if self.params.smooth and len(us) > 2:
            keep = _shortcut(self._w, self._trav, rows, cols, us, vs)
            us, vs = us[keep], vs[keep]
        cost_px = sum(segment_cost(self._w, rows, cols, us[k], vs[k], us[k + 1], vs[k + 1]) for k in range(len(us) - 1))
        xs, ys = pixel_to_world(grid, us, vs)
        xs, ys = np.atleast_1d(xs), np.atleast_1d(ys)
        yaws = np.empty(len(xs))
        if len(xs) > 1:
            yaws[:-1] = np.arctan2(np.diff(ys), np.diff(xs))
        yaws[0] = wrap_angle(start[2])
        yaws[-1] = wrap_angle(goal[2])
        poses = np.column_stack([xs, ys, yaws])
        res = grid.resolution
        return Path(poses=poses, cost=float(cost_px * res), expansions=int(expansions),
                    planning_time_s=time.perf_counter() - t0, planner=self.name,
                    info={"search_cost": float(search_cost * res)})
