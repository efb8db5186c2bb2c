"""BASELINES for the planner benchmark (``mission bench planners``); not for use by the robot.

* :func:`textbook_lattice_astar`: a textbook pure-Python ``heapq`` A* over the same lattice as
  :class:`navigation.lattice.LatticePlanner` (same primitives, costs, collision test, binning
  and goal test), with the Euclidean (x, y, heading) heuristic alone.
* :func:`build_lattice_graph` + :func:`networkx_lattice_astar`: ``networkx.astar_path`` on an
  explicit graph of the same lattice. A lattice with continuous poses is only a fixed graph once
  every bin has a representative pose; here it is the pose of the cheapest arrival from the start
  (a compiled Dijkstra sweep over the whole reachable lattice), and the edges are the allowed
  primitives from it. A virtual node ``"goal"`` joins, at cost 0, every bin whose
  representative pose is within the goal tolerance.
"""

from __future__ import annotations

import heapq
import math
import time

import numba
import numpy as np

from navigation import _core
from navigation.errors import NoPathFound
from navigation.lattice import LatticeParams, LatticePlanner, heading_tables, make_primitives
from navigation.planning import Pose, world_to_pixel
from robot_api.geometry import wrap_angle


def _setup(planner: LatticePlanner, start: Pose, goal: Pose):
    grid = planner.costmap.grid
    prm: LatticeParams = planner.params
    su, sv = world_to_pixel(grid, start[0], start[1])
    gu, gv = world_to_pixel(grid, goal[0], goal[1])
    yaw0 = wrap_angle(start[2] - grid.origin[2])
    gyaw = wrap_angle(goal[2] - grid.origin[2])
    prims = make_primitives(yaw0, params=prm)
    ok, turns = heading_tables(prims, gyaw, prm.yaw_tolerance)
    return grid, prm, prims, su, sv, gu, gv, ok, turns


def textbook_lattice_astar(planner: LatticePlanner, start: Pose, goal: Pose, *, time_budget_s: float = 120.0) -> dict:
    """BASELINE: pure-Python heapq lattice A*, Euclidean (x, y, heading) heuristic only.

    Returns ``{"cost": metres, "expansions": int, "poses": int, "timed_out": bool}``; raises
    NoPathFound when the lattice is exhausted.
    """
    grid, prm, prims, su, sv, gu, gv, ok, turns = _setup(planner, start, goal)
    rows, cols = grid.shape
    n = prims.n
    trav = bytes(planner._trav)          # plain Python containers, as a textbook would use
    w = planner._w.tolist()
    du, dv, mu, mv = prims.du.tolist(), prims.dv.tolist(), prims.mu.tolist(), prims.mv.tolist()
    dk, pcost = prims.dk.tolist(), prims.cost.tolist()
    moves = prims.moves.tolist()
    ok, turns = ok.tolist(), turns.tolist()
    tol = prm.goal_tolerance_xy / grid.resolution
    seg = _core._segment_free
    floor, hypot = math.floor, math.hypot

    def bin_of(x, y, k):
        return ((rows - 1 - floor(y)) * cols + floor(x)) * n + k

    t0 = time.perf_counter()
    best = {bin_of(su, sv, 0): 0.0}
    closed = set()
    parent = {}
    heap = [(0.0, 0.0, su, sv, 0, None)]
    expansions = 0
    while heap:
        f, g, x, y, k, par = heapq.heappop(heap)
        b = bin_of(x, y, k)
        if b in closed or g > best[b]:
            continue
        closed.add(b)
        parent[b] = par
        if ok[k] and hypot(x - gu, y - gv) <= tol:
            count, node = 0, b
            while node is not None:
                count, node = count + 1, parent[node]
            return {"cost": g * grid.resolution, "expansions": expansions, "poses": count, "timed_out": False}
        expansions += 1
        if (expansions & 1023) == 0 and time.perf_counter() - t0 > time_budget_s:
            return {"cost": math.nan, "expansions": expansions, "poses": 0, "timed_out": True}
        for p in range(len(dk)):
            k2 = (k + dk[p]) % n
            if moves[p]:
                x2, y2 = x + du[k][p], y + dv[k][p]
                if not seg(trav, rows, cols, x, y, x2, y2):
                    continue
                if dk[p] != 0:
                    mcu, mcv = floor(x + mu[k][p]), floor(y + mv[k][p])
                    if mcu < 0 or mcv < 0 or mcu >= cols or mcv >= rows or trav[(rows - 1 - mcv) * cols + mcu] == 0:
                        continue
            else:
                x2, y2 = x, y
            cell2 = (rows - 1 - floor(y2)) * cols + floor(x2)
            b2 = cell2 * n + k2
            if b2 in closed:
                continue
            g2 = g + pcost[p] * w[cell2]
            if g2 >= best.get(b2, math.inf):
                continue
            best[b2] = g2
            h = max(hypot(x2 - gu, y2 - gv) - tol, turns[k2])
            heapq.heappush(heap, (g2 + h, g2, x2, y2, k2, b))
    raise NoPathFound("textbook baseline: lattice exhausted without reaching the goal")


@numba.njit(cache=True)
def _sweep(trav, w, rows, cols, n, su, sv, du, dv, mu, mv, dk, pcost, moves):
    """Dijkstra over the whole lattice from the start: representative poses and all edges."""
    P = dk.shape[0]
    nb = rows * cols * n
    flag = np.zeros(nb, dtype=np.uint8)
    best = np.empty(nb, dtype=np.float64)
    cap = 1 << 16
    nx_ = np.empty(cap)
    ny_ = np.empty(cap)
    nk_ = np.empty(cap, dtype=np.int64)
    ng_ = np.empty(cap)
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    esrc = np.empty(cap, dtype=np.int64)
    edst = np.empty(cap, dtype=np.int64)
    ecost = np.empty(cap)
    rep_b = np.empty(cap, dtype=np.int64)
    rep_x = np.empty(cap)
    rep_y = np.empty(cap)
    rep_k = np.empty(cap, dtype=np.int64)
    ne = 0
    nr = 0
    nx_[0] = su
    ny_[0] = sv
    nk_[0] = 0
    ng_[0] = 0.0
    count = 1
    b0 = ((rows - 1 - int(math.floor(sv))) * cols + int(math.floor(su))) * n
    flag[b0] = 1
    best[b0] = 0.0
    size = _core.heap_push(keys, vals, 0, 0.0, 0)
    while size > 0:
        g, i, size = _core.heap_pop(keys, vals, size)
        x = nx_[i]
        y = ny_[i]
        k = nk_[i]
        cell = (rows - 1 - int(math.floor(y))) * cols + int(math.floor(x))
        b = cell * n + k
        if flag[b] == 2 or g > best[b]:
            continue
        flag[b] = 2
        if nr == rep_b.shape[0]:
            rep_b, rep_k = _core.heap_grow(rep_b, rep_k)
            rep_x, rep_y = _core.heap_grow(rep_x, rep_y)
        rep_b[nr] = b
        rep_x[nr] = x
        rep_y[nr] = y
        rep_k[nr] = k
        nr += 1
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
                cell2 = (rows - 1 - int(math.floor(y2))) * cols + int(math.floor(x2))
            else:
                x2 = x
                y2 = y
                cell2 = cell
            b2 = cell2 * n + k2
            c = pcost[p] * w[cell2]
            if ne == esrc.shape[0]:
                esrc, edst = _core.heap_grow(esrc, edst)
                ecost, _unused = _core.heap_grow(ecost, ecost)
            esrc[ne] = b
            edst[ne] = b2
            ecost[ne] = c
            ne += 1
            g2 = g + c
            if flag[b2] == 2 or (flag[b2] == 1 and g2 >= best[b2]):
                continue
            flag[b2] = 1
            best[b2] = g2
            if count == nx_.shape[0]:
                nx_, ny_ = _core.heap_grow(nx_, ny_)
                nk_, _u2 = _core.heap_grow(nk_, nk_)
                ng_, _u3 = _core.heap_grow(ng_, ng_)
            nx_[count] = x2
            ny_[count] = y2
            nk_[count] = k2
            ng_[count] = g2
            if size == keys.shape[0]:
                keys, vals = _core.heap_grow(keys, vals)
            size = _core.heap_push(keys, vals, size, g2, count)
            count += 1
    return esrc[:ne], edst[:ne], ecost[:ne], rep_b[:nr], rep_x[:nr], rep_y[:nr], rep_k[:nr]


def build_lattice_graph(planner: LatticePlanner, start: Pose, goal: Pose):
    """BASELINE: the explicit lattice graph for networkx (see the module docstring).

    Returns ``(graph, start_node, heuristic, info)``; ``heuristic(node, "goal")`` is the same
    Euclidean (x, y, heading) lower bound as the textbook baseline's.
    """
    import networkx as nx

    grid, prm, prims, su, sv, gu, gv, ok, turns = _setup(planner, start, goal)
    rows, cols = grid.shape
    t0 = time.perf_counter()
    esrc, edst, ecost, rb, rx, ry, rk = _sweep(planner._trav, planner._w, rows, cols, prims.n, su, sv,
                                               prims.du, prims.dv, prims.mu, prims.mv, prims.dk, prims.cost, prims.moves)
    t_sweep = time.perf_counter() - t0
    G = nx.DiGraph()
    G.add_weighted_edges_from(zip(esrc.tolist(), edst.tolist(), ecost.tolist()))
    tol = prm.goal_tolerance_xy / grid.resolution
    reach = ok[rk] & (np.hypot(rx - gu, ry - gv) <= tol)
    G.add_weighted_edges_from((int(b), "goal", 0.0) for b in rb[reach])
    rep = dict(zip(rb.tolist(), zip(rx.tolist(), ry.tolist(), rk.tolist())))
    turns_l = turns.tolist()

    def heuristic(node, _target):
        if node == "goal" or node not in rep:
            return 0.0
        x, y, k = rep[node]
        return max(math.hypot(x - gu, y - gv) - tol, turns_l[k])

    start_node = int(((rows - 1 - math.floor(sv)) * cols + math.floor(su)) * prims.n)
    info = {"nodes": G.number_of_nodes(), "edges": G.number_of_edges(), "sweep_s": t_sweep,
            "build_s": time.perf_counter() - t0}
    return G, start_node, heuristic, info


def networkx_lattice_astar(G, start_node, heuristic, *, resolution: float) -> dict:
    """BASELINE: ``networkx.astar_path`` from the start bin to the virtual goal node."""
    import networkx as nx

    try:
        path = nx.astar_path(G, start_node, "goal", heuristic=heuristic, weight="weight")
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        raise NoPathFound("networkx baseline: no path to the goal in the lattice graph") from None
    return {"cost": nx.path_weight(G, path, "weight") * resolution, "poses": len(path) - 1}
