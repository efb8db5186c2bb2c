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
below ``INSCRIBED``. Its cost is ``length * factor * (1 + cost_penalty * c / 252)`` pixels, c
the costmap cost at its end cell (the extra cost near walls); factor is ``turn_cost_factor`` for
arcs, 1 for straight steps. Reported costs are in metres.

The heuristic is the larger of (a) the Euclidean (x, y, heading) lower bound: the straight-line
distance less the goal tolerance, or the arc length of the turns still needed, whichever is
larger (admissible); and (b) the obstacle heuristic of Nav2 Smac: a 16-connected Dijkstra over
the costmap from the goal cell with the same weights, times ``obstacle_heuristic_weight``. Like
Smac's it is not strictly admissible, so paths may cost slightly more than the optimum (the
benchmark measures how much against a textbook A* with the admissible heuristic alone).

The Dijkstra (:class:`Dijkstra16`) is exact but bucketed (a ring of buckets one least move cost
wide, O(1) queue operations) and lazy, as Smac's is: it settles cells up to the start before the
search, then further only when the search asks for a cell not yet settled. Values are identical
to a full binary-heap Dijkstra; ``path.info['heuristic_time_s']`` is the time up to the start
(later settling is inside the search time) and ``heuristic_cells`` the cells settled in all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from navigation import _core
from navigation.costmap import INSCRIBED, Costmap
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


PAD = 2  # border of untraversable cells around the padded weight grid (a 16-connected move reaches 2)


def padded_weights(w: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """The flat per-cell weights ``w`` (rows * cols) with a border of ``PAD`` inf cells.

    Cell ``(r, c)`` is at ``(r + PAD) * (cols + 2 PAD) + c + PAD``; the border lets the
    Dijkstra skip bounds checks.
    """
    wp = np.full((rows + 2 * PAD, cols + 2 * PAD), np.inf)
    wp[PAD:-PAD, PAD:-PAD] = np.asarray(w, dtype=np.float64).reshape(rows, cols)
    return wp.ravel()


@numba.njit(cache=True)
def _moves16(colsp):
    """The 16 moves on the padded grid: flat offset, length, and the two cells the segment crosses."""
    dr = np.array([0, 0, 1, -1, 1, 1, -1, -1, 1, 1, -1, -1, 2, 2, -2, -2])
    dc = np.array([1, -1, 0, 0, 1, -1, 1, -1, 2, -2, 2, -2, 1, -1, 1, -1])
    off = np.empty(16, dtype=np.int64)
    ln = np.empty(16)
    x1 = np.zeros(16, dtype=np.int64)  # crossed cells (offsets; 0 = the cell itself)
    x2 = np.zeros(16, dtype=np.int64)
    for k in range(16):
        a, b = dr[k], dc[k]
        off[k] = a * colsp + b
        ln[k] = math.hypot(a, b)
        sr = 1 if a > 0 else -1
        sc = 1 if b > 0 else -1
        if abs(a) == 1 and abs(b) == 1:
            x1[k] = b
            x2[k] = a * colsp
        elif abs(a) == 1 and abs(b) == 2:
            x1[k] = sc
            x2[k] = a * colsp + sc
        elif abs(a) == 2 and abs(b) == 1:
            x1[k] = sr * colsp
            x2[k] = sr * colsp + b
    return off, ln, x1, x2


class Dijkstra16:
    """A resumable, exact 16-connected Dijkstra from one goal cell on padded weights.

    The queue is a ring of buckets of width ``delta``, the least cost of any move (the least
    finite weight, a move being at least one pixel long). Cells of the lowest non-empty bucket
    cannot improve one another (a move adds at least ``delta``), so they are all final and may
    be settled in any order: the distances are exactly those of a binary-heap Dijkstra, with
    O(1) queue operations (each cell sits in one doubly linked bucket list; a decrease-key
    moves it). Settling stops as soon as a requested cell is final (:meth:`settle`), so a
    search can ask only for what it needs; a settled cell's value never changes afterwards.

    Attributes: ``dist`` (flat padded, pixels, inf until reached), ``flag`` (0 unseen,
    1 queued, 2 settled) and ``state`` (current bucket, queued count, bucket width, ring size)
    are numpy arrays the compiled searches advance in place.
    """

    def __init__(self, wp: np.ndarray, colsp: int, goal: int, *, wmin: float, wmax: float) -> None:
        if not wmin > 0:
            raise ValueError(f"cell weights must be > 0 (least {wmin!r})")
        n = wp.shape[0]
        self.wp, self.colsp = wp, colsp
        self.dist = np.full(n, np.inf)
        self.flag = np.zeros(n, dtype=np.uint8)
        self.nxt = np.empty(n, dtype=np.int32)
        self.prv = np.empty(n, dtype=np.int32)
        delta = float(wmin)
        nb = int(math.sqrt(5.0) * wmax / delta) + 3  # a move spans fewer buckets than the ring holds
        self.head = np.full(nb, -1, dtype=np.int64)
        self.fstate = np.array([delta])
        self.state = np.zeros(2, dtype=np.int64)  # current bucket, queued count
        if np.isfinite(wp[goal]):
            _dij_push(self.head, self.nxt, self.prv, goal, 0)
            self.dist[goal] = 0.0
            self.flag[goal] = 1
            self.state[1] = 1

    @property
    def args(self) -> tuple:
        """The arrays :func:`dijkstra16_settle` takes, in order (after ``target``)."""
        return (self.wp, self.colsp, self.dist, self.flag, self.nxt, self.prv, self.head, self.state, self.fstate)

    def settle(self, target: int) -> float:
        """Settle padded cell ``target`` (``< 0``: every reachable cell); returns its cost-to-go."""
        dijkstra16_settle(target, *self.args)
        return float(self.dist[target]) if target >= 0 else 0.0


@numba.njit(cache=True)
def _dij_push(head, nxt, prv, j, b):
    s = b % head.shape[0]
    h = head[s]
    nxt[j] = h
    prv[j] = -1
    if h >= 0:
        prv[h] = j
    head[s] = j


@numba.njit(cache=True)
def dijkstra16_settle(target, wp, colsp, dist, flag, nxt, prv, head, state, fstate):
    """Advance a :class:`Dijkstra16` until padded cell ``target`` is settled (``< 0``: to the end).

    A move costs its length times the mean weight of its two end cells and needs its end cell
    and the cells its segment crosses finite.
    """
    off, ln, x1, x2 = _moves16(colsp)
    for k in range(16):
        ln[k] *= 0.5
    nb = head.shape[0]
    inv = 1.0 / fstate[0]
    cur = state[0]
    live = state[1]
    while live > 0:
        if target >= 0 and flag[target] == 2:
            break
        s = cur % nb
        i = head[s]
        if i < 0:
            cur += 1
            continue
        j0 = nxt[i]
        head[s] = j0
        if j0 >= 0:
            prv[j0] = -1
        live -= 1
        flag[i] = 2
        d = dist[i]
        wi = wp[i]
        for k in range(16):
            j = i + off[k]
            fj = flag[j]
            if fj == 2:
                continue
            wj = wp[j]
            if wj == np.inf or wp[i + x1[k]] == np.inf or wp[i + x2[k]] == np.inf:
                continue
            nd = d + ln[k] * (wi + wj)
            if fj == 0:
                flag[j] = 1
                dist[j] = nd
                _dij_push(head, nxt, prv, j, int(nd * inv))
                live += 1
            elif nd < dist[j]:
                ob = int(dist[j] * inv)
                b = int(nd * inv)
                dist[j] = nd
                if b != ob:
                    p = prv[j]
                    q = nxt[j]
                    if p >= 0:
                        nxt[p] = q
                    else:
                        head[ob % nb] = q
                    if q >= 0:
                        prv[q] = p
                    _dij_push(head, nxt, prv, j, b)
    state[0] = cur
    state[1] = live


def dijkstra16(w, rows, cols, goal):
    """Cost-to-go (pixels) from every cell to cell ``goal``, 16-connected; inf where unreachable.

    ``w`` is the flat per-cell weight (inf on untraversable cells), ``goal`` a flat cell index
    ``row * cols + col``; returns a flat (rows * cols) array. A move costs its length times the
    mean weight of its two end cells and needs the cells its segment crosses free.
    """
    colsp = cols + 2 * PAD
    wp = padded_weights(w, rows, cols)
    fin = w[np.isfinite(w)]
    gp = (goal // cols + PAD) * colsp + goal % cols + PAD
    dij = Dijkstra16(wp, colsp, gp, wmin=fin.min() if fin.size else 1.0, wmax=fin.max() if fin.size else 1.0)
    dij.settle(-1)
    return dij.dist.reshape(rows + 2 * PAD, colsp)[PAD:-PAD, PAD:-PAD].ravel().copy()


@numba.njit(cache=True)
def _lattice_search(w, trav, rows, cols, dwp, dcolsp, ddist, dflag, dnxt, dprv, dhead, dstate, dfstate, use_h2d, su, sv, gu, gv, gyaw, yaw0, n,
                    du, dv, mu, mv, dk, pcost, moves, tol_xy, kgoal_ok, turns, h2d_weight,
                    max_exp, time_budget):
    t_start = _core.clock()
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
        rows, cols = grid.shape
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
        status, us, vs, ks, ps, expansions, cost_px = _lattice_search(
            self._w, self._trav, rows, cols, *dij.args, prm.obstacle_heuristic, su, sv, gu, gv, gyaw, yaw0, prims.n,
            prims.du, prims.dv, prims.mu, prims.mv, prims.dk, prims.cost, prims.moves,
            prm.goal_tolerance_xy / res, *heading_tables(prims, gyaw, prm.yaw_tolerance),
            prm.obstacle_heuristic_weight,
            prm.max_expansions, prm.time_budget_s - t_h)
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
