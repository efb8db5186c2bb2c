"""Orientation-lattice A* over ``(x, y, heading)`` (the original system's fine motion, done right).

States are poses ``(u, v, yaw)`` kept *continuous* per search node (local pixels: u along the
columns, v up the rows; yaw in the map frame less the origin's yaw), with the headings
``yaw_k = start_yaw + k * 2 pi / n``. Only the closed set is binned, by ``(cell, k)``: Hybrid-A*
style. Naive rounding of a 1.5 px step to cells would send the 22.5, 45 and 67.5 degree headings
all by (1, 1) and leave half the states unreachable; here every successive pair of poses of a
path differs by exactly one motion primitive.

Primitives (``n`` in {8, 16}, step ``s`` pixels along the path):

* ``F`` forward: a straight step of length s;
* ``L`` / ``R`` left- / right-and-forward: a circular arc of length s turning by ``+-2 pi / n``
  (radius ``s n / 2 pi``), i.e. constant (v, omega) for a differential drive;
* optionally ``CCW`` / ``CW``: rotation in place by ``+-2 pi / n``.

A primitive is allowed when every cell its chord touches and the cell of its arc midpoint are
below ``INSCRIBED`` (so never unknown: ``NO_INFORMATION``, 255). Its cost is ``length * factor *
(1 + cost_penalty * c / 252)`` pixels, c the costmap cost at its end cell (the extra cost near
walls); factor is ``turn_cost_factor`` for arcs, 1 for straight steps. Reported costs are in
metres.

The heuristic is the larger of (a) the Euclidean (x, y, heading) lower bound: the straight-line
distance less the goal tolerance, or the arc length of the turns still needed, whichever is
larger (admissible); and (b) the obstacle heuristic of Nav2 Smac: a 16-connected Dijkstra over
the costmap from the goal cell with the same weights, times ``obstacle_heuristic_weight``. Like
Smac's it is not strictly admissible, so paths may cost slightly more than the optimum (the
benchmark measures how much against a textbook A* with the admissible heuristic alone).

The Dijkstra (:class:`navigation.dijkstra16.Dijkstra16`, in its own module) is exact but
bucketed (a ring of buckets one least move cost wide, O(1) queue operations) and lazy, as Smac's
is: it settles cells up to the start before the search, then further only when the search asks
for a cell not yet settled. Values are identical to a full binary-heap Dijkstra;
``path.info['heuristic_time_s']`` is the time up to the start (later settling is inside the
search time) and ``heuristic_cells`` the cells settled in all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from navigation import _core
from navigation.costmap import INSCRIBED, NO_INFORMATION, Costmap
from navigation.dijkstra16 import PAD, Dijkstra16, dijkstra16_settle, padded_weights
from navigation.errors import GoalOccupied, NoPathFound, PlanningTimedOut, StartOccupied
from navigation.planner2d import cell_weights
from navigation.planning import Path, Pose, pixel_cell, pixel_to_world, world_to_pixel
from robot_api.geometry import wrap_angle

PRIMITIVE_NAMES = ("F", "L", "R", "CCW", "CW")


@dataclass(frozen=True, kw_only=True)
class LatticeParams:
    """Options of :class:`LatticePlanner`.

    Args:
        headings: number of headings n, 8 or 16.
        step_px: path length of one primitive, pixels (cells).
        turn_cost_factor: cost multiplier of the arcs (>= 1), a mild preference for straight runs.
        rotate_in_place: also allow rotations in place by one heading step.
        rotation_cost_px: cost of one rotation in place, pixels.
        cost_penalty: weight of the costmap cost (see the module docstring).
        goal_tolerance_xy: distance from the goal position that counts as arrived, metres.
        goal_tolerance_yaw: heading error that counts as arrived, radians; None means half a
            heading step (pi / n), the least that every start heading can meet.
        obstacle_heuristic: use the obstacle-aware 2-D cost-to-go (else only the Euclidean one).
        obstacle_heuristic_weight: multiplier of the obstacle heuristic. Like Nav2 Smac's, that
            heuristic is not admissible (the 16-connected metric overestimates straight lines
            by up to 2.75 %), so the search is a mildly weighted A*: on the S-maze the weight
            1.02 costs under 1 % of path cost and saves 95 % of the expansions of weight 1.
        max_expansions: expansion budget.
        time_budget_s: wall-clock budget of the search (heuristic included), seconds.
    """

    headings: int = 16
    step_px: float = 1.5
    turn_cost_factor: float = 1.05
    rotate_in_place: bool = False
    rotation_cost_px: float = 1.0
    cost_penalty: float = 2.0
    goal_tolerance_xy: float = 0.075
    goal_tolerance_yaw: float | None = None
    obstacle_heuristic: bool = True
    obstacle_heuristic_weight: float = 1.02
    max_expansions: int = 5_000_000
    time_budget_s: float = 5.0

    def __post_init__(self) -> None:
        if self.headings not in (8, 16):
            raise ValueError(f"headings: expected 8 or 16, got {self.headings!r}")
        if not self.step_px > 0:
            raise ValueError(f"step_px: expected > 0, got {self.step_px!r}")
        if not self.turn_cost_factor >= 1.0:
            raise ValueError(f"turn_cost_factor: expected >= 1, got {self.turn_cost_factor!r}")
        if not self.goal_tolerance_xy >= 0:
            raise ValueError(f"goal_tolerance_xy: expected >= 0 m, got {self.goal_tolerance_xy!r}")

    @property
    def yaw_tolerance(self) -> float:
        """The goal heading tolerance in radians (resolving the None default)."""
        if self.goal_tolerance_yaw is None:
            return math.pi / self.headings + 1e-9
        return float(self.goal_tolerance_yaw)


@dataclass(frozen=True)
class Primitives:
    """The motion primitives for headings ``yaw_k = yaw0 + k * 2 pi / n`` (local frame).

    Arrays have shape (n, P): end displacement ``(du, dv)`` and arc-midpoint displacement
    ``(mu, mv)`` in pixels, heading change ``dk`` (in steps) and base cost ``cost`` in pixels.
    ``moves[p]`` says whether primitive p translates (rotations in place do not).
    """

    yaw0: float
    n: int
    du: np.ndarray
    dv: np.ndarray
    mu: np.ndarray
    mv: np.ndarray
    dk: np.ndarray
    cost: np.ndarray
    moves: np.ndarray
    names: tuple[str, ...]

    @property
    def dtheta(self) -> float:
        return 2.0 * math.pi / self.n

    @property
    def tables(self) -> tuple:
        """The lattice as the compiled search takes it: ``(n, du, dv, mu, mv, dk, cost, moves)``."""
        return (self.n, self.du, self.dv, self.mu, self.mv, self.dk, self.cost, self.moves)


def make_primitives(yaw0: float, *, params: LatticeParams) -> Primitives:
    """Build the primitive table for start heading ``yaw0`` (radians, local frame)."""
    n = params.headings
    s = params.step_px
    dth = 2.0 * math.pi / n
    radius = s / dth
    chord = 2.0 * radius * math.sin(dth / 2.0)
    half_chord = 2.0 * radius * math.sin(dth / 4.0)
    names = PRIMITIVE_NAMES[: 5 if params.rotate_in_place else 3]
    P = len(names)
    du, dv, mu, mv = (np.zeros((n, P)) for _ in range(4))
    dk = np.zeros(P, dtype=np.int64)
    cost = np.zeros(P)
    moves = np.zeros(P, dtype=np.bool_)
    for k in range(n):
        yaw = yaw0 + k * dth
        du[k, 0], dv[k, 0] = s * math.cos(yaw), s * math.sin(yaw)
        mu[k, 0], mv[k, 0] = 0.5 * du[k, 0], 0.5 * dv[k, 0]
        for p, sign in ((1, 1.0), (2, -1.0)):
            du[k, p] = chord * math.cos(yaw + sign * dth / 2.0)
            dv[k, p] = chord * math.sin(yaw + sign * dth / 2.0)
            mu[k, p] = half_chord * math.cos(yaw + sign * dth / 4.0)
            mv[k, p] = half_chord * math.sin(yaw + sign * dth / 4.0)
    dk[:3] = (0, 1, -1)
    cost[:3] = (s, s * params.turn_cost_factor, s * params.turn_cost_factor)
    moves[:3] = True
    if params.rotate_in_place:
        dk[3:] = (1, -1)
        cost[3:] = params.rotation_cost_px
    return Primitives(yaw0=yaw0, n=n, du=du, dv=dv, mu=mu, mv=mv, dk=dk, cost=cost, moves=moves, names=names)


def min_turn_cost(prims: Primitives) -> float:
    """The least cost of changing the heading by one step, pixels."""
    return float(min(prims.cost[p] for p in range(len(prims.names)) if prims.dk[p] != 0))


def heading_tables(prims: Primitives, goal_yaw: float, yaw_tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Per heading k: whether it meets the goal heading, and the least cost of the turns left.

    Returns ``(ok, turn_cost)``: bool (n,) and float (n,) pixels; ``goal_yaw`` local, radians.
    """
    dth = prims.dtheta
    err = np.abs([wrap_angle(goal_yaw - (prims.yaw0 + k * dth)) for k in range(prims.n)])
    ok = err <= yaw_tolerance
    steps = np.maximum(0.0, np.ceil((err - yaw_tolerance) / dth - 1e-9))
    return ok, steps * min_turn_cost(prims)


@numba.njit(cache=True)
def _lattice_search(grid, tables, task, dij, limits):
    """The A* itself. Its inputs, grouped in plain tuples (numba types those in C on each call;
    named tuples would cost microseconds in Python):

    * ``grid``: ``(w, trav, rows, cols)``, the flat per-cell weights (``cell_weights``, inf where
      untraversable), the flat traversability mask (uint8, 1 below ``INSCRIBED``) and the shape;
    * ``tables``: ``Primitives.tables``, ``(n, du, dv, mu, mv, dk, cost, moves)``;
    * ``task``: ``(su, sv, gu, gv, tol_xy, kgoal_ok, turns)``, start and goal in local pixels,
      the goal tolerance in pixels and :func:`heading_tables` for the goal heading;
    * ``dij``: ``Dijkstra16.args``, the lazy obstacle heuristic (advanced in place);
    * ``limits``: ``(use_h2d, h2d_weight, max_exp, time_budget)``, whether to use the obstacle
      heuristic and its weight, the expansion budget and the time budget in seconds.

    Returns ``(status, us, vs, ks, ps, expansions, cost_px)``: the path's poses in local
    pixels, their heading indices and the primitive into each (-1 for the start).
    """
    t_start = _core.clock()
    w, trav, rows, cols = grid
    n, du, dv, mu, mv, dk, pcost, moves = tables
    su, sv, gu, gv, tol_xy, kgoal_ok, turns = task
    dwp, dcolsp, ddist, dflag, dnxt, dprv, dhead, dstate, dfstate = dij
    use_h2d, h2d_weight, max_exp, time_budget = limits
    P = dk.shape[0]
    nbins = rows * cols * n
    flag = np.zeros(nbins, dtype=np.uint8)  # 0 unseen, 1 open (best valid), 2 closed
    best = np.empty(nbins, dtype=np.float64)
    cap = 1 << 16
    nx = np.empty(cap, dtype=np.float64)
    ny = np.empty(cap, dtype=np.float64)
    nk = np.empty(cap, dtype=np.int64)
    ng = np.empty(cap, dtype=np.float64)
    npar = np.empty(cap, dtype=np.int64)
    nprim = np.empty(cap, dtype=np.int64)
    keys = np.empty(cap, dtype=np.float64)
    vals = np.empty(cap, dtype=np.int64)
    count = 1
    nx[0] = su
    ny[0] = sv
    nk[0] = 0
    ng[0] = 0.0
    npar[0] = -1
    nprim[0] = -1
    cu = int(math.floor(su))
    cv = int(math.floor(sv))
    b0 = ((rows - 1 - cv) * cols + cu) * n
    flag[b0] = 1
    best[b0] = 0.0
    size = _core.heap_push(keys, vals, 0, 0.0, 0)
    expansions = 0
    status = _core.EXHAUSTED
    goal_node = -1
    while size > 0:
        f, i, size = _core.heap_pop(keys, vals, size)
        x = nx[i]
        y = ny[i]
        k = nk[i]
        cell = (rows - 1 - int(math.floor(y))) * cols + int(math.floor(x))
        b = cell * n + k
        if flag[b] == 2 or ng[i] > best[b]:
            continue
        flag[b] = 2
        if kgoal_ok[k] and math.hypot(x - gu, y - gv) <= tol_xy:
            status = _core.FOUND
            goal_node = i
            break
        expansions += 1
        if expansions > max_exp:
            status = _core.OUT_OF_EXPANSIONS
            break
        if (expansions & 2047) == 0 and _core.clock() - t_start > time_budget:
            status = _core.OUT_OF_TIME
            break
        gi = ng[i]
        for p in range(P):
            k2 = (k + dk[p]) % n
            if moves[p]:
                x2 = x + du[k, p]
                y2 = y + dv[k, p]
                if not _core.segment_free(trav, rows, cols, x, y, x2, y2):
                    continue
                if dk[p] != 0:
                    mcu = int(math.floor(x + mu[k, p]))
                    mcv = int(math.floor(y + mv[k, p]))
                    if mcu < 0 or mcv < 0 or mcu >= cols or mcv >= rows or trav[(rows - 1 - mcv) * cols + mcu] == 0:
                        continue
                r2 = rows - 1 - int(math.floor(y2))
                c2 = int(math.floor(x2))
                cell2 = r2 * cols + c2
            else:
                x2 = x
                y2 = y
                r2 = rows - 1 - int(math.floor(y))
                c2 = int(math.floor(x))
                cell2 = cell
            b2 = cell2 * n + k2
            if flag[b2] == 2:
                continue
            g2 = gi + pcost[p] * w[cell2]
            if flag[b2] == 1 and g2 >= best[b2]:
                continue
            pc = (r2 + PAD) * dcolsp + c2 + PAD  # the obstacle heuristic, settled on demand
            if dflag[pc] != 2:
                dijkstra16_settle(pc, dwp, dcolsp, ddist, dflag, dnxt, dprv, dhead, dstate, dfstate)
            hd = ddist[pc]
            if not np.isfinite(hd):
                continue
            flag[b2] = 1
            best[b2] = g2
            d = math.hypot(x2 - gu, y2 - gv) - tol_xy
            h = max(d, turns[k2])
            if use_h2d:
                h = max(h, hd * h2d_weight)
            if count == nx.shape[0]:
                m = 2 * count
                nx2 = np.empty(m, dtype=np.float64)
                nx2[:count] = nx
                nx = nx2
                ny2 = np.empty(m, dtype=np.float64)
                ny2[:count] = ny
                ny = ny2
                nk2 = np.empty(m, dtype=np.int64)
                nk2[:count] = nk
                nk = nk2
                ng2 = np.empty(m, dtype=np.float64)
                ng2[:count] = ng
                ng = ng2
                np2 = np.empty(m, dtype=np.int64)
                np2[:count] = npar
                npar = np2
                nq2 = np.empty(m, dtype=np.int64)
                nq2[:count] = nprim
                nprim = nq2
            nx[count] = x2
            ny[count] = y2
            nk[count] = k2
            ng[count] = g2
            npar[count] = i
            nprim[count] = p
            if size == keys.shape[0]:
                keys, vals = _core.heap_grow(keys, vals)
            size = _core.heap_push(keys, vals, size, g2 + h + 1e-6 * h, count)
            count += 1
    if status != _core.FOUND:
        e = np.empty(0, dtype=np.float64)
        return status, e, e, np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), expansions, np.inf
    m = 0
    i = goal_node
    while i != -1:
        m += 1
        i = npar[i]
    ox = np.empty(m)
    oy = np.empty(m)
    ok = np.empty(m, dtype=np.int64)
    op = np.empty(m, dtype=np.int64)
    i = goal_node
    for j in range(m - 1, -1, -1):
        ox[j] = nx[i]
        oy[j] = ny[i]
        ok[j] = nk[i]
        op[j] = nprim[i]
        i = npar[i]
    return status, ox, oy, ok, op, expansions, ng[goal_node]


class LatticePlanner:
    """Orientation-lattice A* on a :class:`Costmap` (implements :class:`navigation.planning.Planner`).

    Args:
        costmap: the inflated costmap; its grid gives the map frame.
        params: options (see :class:`LatticeParams`).
    """

    name = "lattice"

    def __init__(self, costmap: Costmap, *, params: LatticeParams = LatticeParams()) -> None:
        self.costmap = costmap
        self.params = params
        self._w = cell_weights(costmap.cost, params.cost_penalty)
        self._trav = np.ascontiguousarray((costmap.cost < INSCRIBED).ravel().astype(np.uint8))
        rows, cols = costmap.grid.shape
        self._grid = (self._w, self._trav, rows, cols)  # as _lattice_search takes the map
        self._colsp = cols + 2 * PAD
        self._wp = padded_weights(self._w, rows, cols)
        fin = self._w[np.isfinite(self._w)]
        self._wrange = (float(fin.min()), float(fin.max())) if fin.size else (1.0, 1.0)

    def _dijkstra(self, goal_cell: int) -> Dijkstra16:
        """A fresh obstacle-heuristic Dijkstra from flat cell ``goal_cell`` (nothing settled)."""
        cols = self.costmap.grid.cols
        gp = (goal_cell // cols + PAD) * self._colsp + goal_cell % cols + PAD
        return Dijkstra16(self._wp, self._colsp, gp, wmin=self._wrange[0], wmax=self._wrange[1])

    def _padded(self, cell: int) -> int:
        cols = self.costmap.grid.cols
        return (cell // cols + PAD) * self._colsp + cell % cols + PAD

    def _pixel_of(self, pose: Pose, error) -> tuple[float, float, int]:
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
        return u, v, r * grid.cols + c

    def heuristic_2d(self, goal: Pose) -> np.ndarray:
        """The obstacle heuristic: cost-to-go to the goal's cell, pixels, as a (rows, cols) array."""
        u, v, g = self._pixel_of(goal, GoalOccupied)
        rows, cols = self.costmap.grid.shape
        dij = self._dijkstra(g)
        dij.settle(-1)
        return dij.dist.reshape(rows + 2 * PAD, self._colsp)[PAD:-PAD, PAD:-PAD].copy()

    def plan(self, start: Pose, goal: Pose) -> Path:
        """Plan from ``start`` to ``goal`` (map frame ``(x, y, yaw)``, metres, radians).

        The path's first pose is ``start``; the last is within ``goal_tolerance_xy`` and the
        yaw tolerance of ``goal``; successive poses differ by exactly one primitive (their names
        are in ``path.info['primitives']``).
        """
        t0 = time.perf_counter()
        prm = self.params
        grid = self.costmap.grid
        res = grid.resolution
        su, sv, s_cell = self._pixel_of(start, StartOccupied)
        gu, gv, g_cell = self._pixel_of(goal, GoalOccupied)
        oyaw = grid.origin[2]
        yaw0 = wrap_angle(start[2] - oyaw)
        gyaw = wrap_angle(goal[2] - oyaw)
        prims = make_primitives(yaw0, params=prm)
        dij = self._dijkstra(g_cell)  # settled lazily: up to the start now, the rest as the search asks
        h_start = dij.settle(self._padded(s_cell))
        t_h = time.perf_counter() - t0
        if not np.isfinite(h_start):
            raise NoPathFound(f"no path from ({start[0]:.3f}, {start[1]:.3f}) to ({goal[0]:.3f}, {goal[1]:.3f}): "
                              "the goal is not connected to the start in the costmap")
        task = (su, sv, gu, gv, prm.goal_tolerance_xy / res, *heading_tables(prims, gyaw, prm.yaw_tolerance))
        limits = (prm.obstacle_heuristic, prm.obstacle_heuristic_weight, prm.max_expansions, prm.time_budget_s - t_h)
        status, us, vs, ks, ps, expansions, cost_px = _lattice_search(self._grid, prims.tables, task, dij.args, limits)
        if status == _core.EXHAUSTED:
            raise NoPathFound(f"no lattice path from ({start[0]:.3f}, {start[1]:.3f}) to ({goal[0]:.3f}, {goal[1]:.3f}) "
                              f"with {prm.headings} headings ({expansions} states expanded)")
        if status != _core.FOUND:
            what = f"{prm.max_expansions} expansions" if status == _core.OUT_OF_EXPANSIONS else f"{prm.time_budget_s:g} s"
            raise PlanningTimedOut(f"lattice search ran out of its budget ({what}) after {expansions} expansions")
        xs, ys = pixel_to_world(grid, us, vs)
        yaws = np.array([wrap_angle(oyaw + yaw0 + k * prims.dtheta) for k in ks])
        poses = np.column_stack([np.atleast_1d(xs), np.atleast_1d(ys), yaws])
        last = poses[-1]
        return Path(poses=poses, cost=float(cost_px * res), expansions=int(expansions),
                    planning_time_s=time.perf_counter() - t0, planner=self.name,
                    info={"heuristic_time_s": t_h, "heuristic_cells": int(np.count_nonzero(dij.flag == 2)),
                          "headings": prm.headings,
                          "primitives": "".join(prims.names[p][0] if p < 3 else ("+" if prims.names[p] == "CCW" else "-")
                                                for p in ps[1:]),
                          "goal_error_xy_m": float(math.hypot(last[0] - goal[0], last[1] - goal[1])),
                          "goal_error_yaw_rad": abs(wrap_angle(last[2] - goal[2]))})
