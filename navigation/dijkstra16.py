"""The obstacle heuristic of :mod:`navigation.lattice`: an exact 16-connected Dijkstra over the
per-cell weights from the goal cell, bucketed and lazy (Nav2 Smac's obstacle heuristic).

The queue is a ring of buckets one least move cost wide (O(1) queue operations); the search
settles cells up to the lattice search's start before it runs, then further only when the search
asks for a cell not yet settled (:func:`dijkstra16_settle`, called from the compiled search).
Values are identical to a full binary-heap Dijkstra (:func:`dijkstra16`, the whole sweep).
Weights live on a grid padded with ``PAD`` untraversable cells, so no move needs a bounds check.
"""

from __future__ import annotations

import math

import numba
import numpy as np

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
