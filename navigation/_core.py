"""Compiled building blocks shared by the planners: a binary heap on flat arrays, a wall clock
for time budgets, and the exact cell traversal of a segment.

All functions are ``numba.njit(cache=True)``. Coordinates here are *local grid pixels*: ``u`` to
the right along the columns, ``v`` up along the rows (``v = rows - row_continuous``), so that
yaw angles keep their map-frame meaning (for an origin with yaw 0). Cell ``(row, col)`` covers
``u in [col, col + 1)``, ``v in [rows - 1 - row, rows - row)``. Masks are flat uint8 arrays in
``row * cols + col`` order, 1 where the robot centre may be.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

# search status codes returned by the compiled searches
FOUND, EXHAUSTED, OUT_OF_EXPANSIONS, OUT_OF_TIME = 0, 1, 2, 3


@numba.njit(cache=True)
def clock() -> float:
    """Wall-clock seconds (``time.perf_counter``), callable from compiled code."""
    with numba.objmode(t="float64"):
        t = time.perf_counter()
    return t


@numba.njit(cache=True)
def heap_grow(keys, vals):
    """Double the capacity of a heap's arrays (returns the new arrays)."""
    n = keys.shape[0]
    k2 = np.empty(2 * n, dtype=keys.dtype)
    v2 = np.empty(2 * n, dtype=vals.dtype)
    k2[:n] = keys
    v2[:n] = vals
    return k2, v2


@numba.njit(cache=True)
def heap_push(keys, vals, size, key, val):
    """Push ``(key, val)`` on a min-heap of ``size`` entries; needs ``size < len(keys)``."""
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= key:
            break
        keys[i] = keys[p]
        vals[i] = vals[p]
        i = p
    keys[i] = key
    vals[i] = val
    return size + 1


@numba.njit(cache=True)
def heap_pop(keys, vals, size):
    """Pop the smallest entry: returns ``(key, val, new_size)``; needs ``size > 0``."""
    top_k = keys[0]
    top_v = vals[0]
    size -= 1
    if size > 0:
        k = keys[size]
        v = vals[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and keys[c + 1] < keys[c]:
                c += 1
            if keys[c] >= k:
                break
            keys[i] = keys[c]
            vals[i] = vals[c]
            i = c
        keys[i] = k
        vals[i] = v
    return top_k, top_v, size


def _segment_free(trav, rows, cols, u0, v0, u1, v1):
    """True if every cell the segment (u0, v0)-(u1, v1) touches is inside and traversable.

    A supercover: Amanatides-Woo traversal in local pixel coordinates; where the segment passes
    exactly through a cell corner both side cells are checked as well. Plain Python on purpose:
    ``segment_free`` is this function compiled, and the textbook baseline calls this one.
    """
    cu = int(math.floor(u0))
    cv = int(math.floor(v0))
    eu = int(math.floor(u1))
    ev = int(math.floor(v1))
    if cu < 0 or cv < 0 or cu >= cols or cv >= rows or trav[(rows - 1 - cv) * cols + cu] == 0:
        return False
    du = u1 - u0
    dv = v1 - v0
    su = 1 if du > 0 else -1
    sv = 1 if dv > 0 else -1
    t_du = math.inf
    t_mu = math.inf
    t_dv = math.inf
    t_mv = math.inf
    if du != 0.0:
        t_du = abs(1.0 / du)
        t_mu = ((cu + 1 - u0) if du > 0 else (u0 - cu)) * t_du
    if dv != 0.0:
        t_dv = abs(1.0 / dv)
        t_mv = ((cv + 1 - v0) if dv > 0 else (v0 - cv)) * t_dv
    n = abs(eu - cu) + abs(ev - cv)
    while n > 0:
        if abs(t_mu - t_mv) < 1e-12:  # through a corner: the two side cells count too
            au = cu + su
            if au < 0 or au >= cols or trav[(rows - 1 - cv) * cols + au] == 0:
                return False
            av = cv + sv
            if av < 0 or av >= rows or trav[(rows - 1 - av) * cols + cu] == 0:
                return False
            cu = au
            cv = av
            t_mu += t_du
            t_mv += t_dv
            n -= 2
        elif t_mu < t_mv:
            cu += su
            t_mu += t_du
            n -= 1
        else:
            cv += sv
            t_mv += t_dv
            n -= 1
        if cu < 0 or cv < 0 or cu >= cols or cv >= rows or trav[(rows - 1 - cv) * cols + cu] == 0:
            return False
    return True


segment_free = numba.njit(cache=True)(_segment_free)
