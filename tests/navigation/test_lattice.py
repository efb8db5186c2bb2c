"""Orientation-lattice A*: primitives, goal tolerance, clearance, typed failures, baselines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation import baselines
from navigation.costmap import inflate
from navigation.dijkstra16 import dijkstra16
from navigation.errors import GoalOccupied, NoPathFound, PlanningTimedOut, StartOccupied
from navigation.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from navigation.lattice import LatticeParams, LatticePlanner
from navigation.planning import Planner
from path_checkers import assert_path_clear, primitive_of, wrap

RES = 0.05


def room(n=48, origin=(0.0, 0.0, 0.0)):
    data = np.zeros((n, n), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = OCCUPIED
    return OccupancyGrid(data=data, resolution=RES, origin=origin)


def small_maze():
    """60 x 60 cells with two walls: an S-shaped route."""
    data = np.zeros((60, 60), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = OCCUPIED
    data[0:40, 20] = OCCUPIED  # rows 0-39 are the top: wall from the top down
    data[20:60, 40] = OCCUPIED  # from the bottom up
    return OccupancyGrid(data=data, resolution=RES)


def check_lattice_path(cm, path, goal, params):
    poses = path.poses
    names = [primitive_of(a, b, step_m=params.step_px * RES, headings=params.headings)
             for a, b in zip(poses[:-1], poses[1:])]
    assert None not in names, "successive poses must differ by exactly one primitive"
    assert "".join(names) == path.info["primitives"]
    assert math.hypot(poses[-1, 0] - goal[0], poses[-1, 1] - goal[1]) <= params.goal_tolerance_xy + 1e-9
    assert abs(wrap(poses[-1, 2] - goal[2])) <= params.yaw_tolerance
    assert_path_clear(cm, poses)


@pytest.mark.parametrize("headings", [8, 16])
def test_maze_path_respects_primitives_tolerance_and_clearance(headings):
    cm = inflate(small_maze())
    params = LatticeParams(headings=headings)
    planner = LatticePlanner(cm, params=params)
    assert isinstance(planner, Planner)
    start, goal = (0.3, 2.6, -math.pi / 2), (2.7, 0.4, math.pi / 2)
    path = planner.plan(start, goal)
    assert tuple(path.poses[0]) == pytest.approx(start)
    check_lattice_path(cm, path, goal, params)
    assert path.expansions > 0 and path.cost > math.hypot(2.4, 2.2)


def test_every_heading_is_reachable_and_matched():
    """With naive rounding the 22.5/67.5 degree headings collapse onto 45; here all 16 are reached."""
    cm = inflate(room())
    params = LatticeParams(headings=16)
    planner = LatticePlanner(cm, params=params)
    start = (0.6, 0.6, 0.0)
    for k in range(16):
        goal = (1.8, 1.5, wrap(k * math.pi / 8))
        path = planner.plan(start, goal)
        check_lattice_path(cm, path, goal, params)
        assert abs(wrap(path.poses[-1, 2] - goal[2])) < 1e-9  # start yaw 0: every k*22.5 deg exists


def test_poses_are_in_the_map_frame_with_an_offset_origin():
    cm = inflate(room(origin=(-1.2, -1.2, 0.0)))
    params = LatticeParams()
    goal = (0.6, 0.3, 0.4)
    path = LatticePlanner(cm, params=params).plan((-0.6, -0.6, 0.1), goal)
    check_lattice_path(cm, path, goal, params)


def test_rotation_in_place_is_optional():
    cm = inflate(room())
    params = LatticeParams(rotate_in_place=True)
    path = LatticePlanner(cm, params=params).plan((1.2, 1.2, 0.0), (1.2, 1.2, math.pi))
    assert set(path.info["primitives"]) <= {"+", "-"} and len(path) == 9


def test_typed_failures():
    data = np.zeros((30, 61), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = data[:, 30] = OCCUPIED
    cm = inflate(OccupancyGrid(data=data, resolution=RES))
    planner = LatticePlanner(cm)
    with pytest.raises(StartOccupied):
        planner.plan((1.525, 0.75, 0.0), (0.75, 0.75, 0.0))  # on the middle wall
    with pytest.raises(GoalOccupied):
        planner.plan((0.75, 0.75, 0.0), (0.05, 0.75, 0.0))  # within the robot radius of the border
    with pytest.raises(NoPathFound):
        planner.plan((0.75, 0.75, 0.0), (2.25, 0.75, 0.0))  # the other room
    tight = LatticePlanner(cm, params=LatticeParams(max_expansions=3))
    with pytest.raises(PlanningTimedOut):
        tight.plan((0.5, 0.5, 0.0), (1.0, 1.0, math.pi))


def unknown_gap_room(free_gap=True):
    """60 x 60 cells split by a wall at row 30: an unknown gap near the left (cols 3-14, the short
    way) and, with ``free_gap``, a free one near the right (cols 45-54)."""
    data = np.zeros((60, 60), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = data[30, :] = OCCUPIED
    data[30, 3:15] = UNKNOWN
    if free_gap:
        data[30, 45:55] = 0
    return OccupancyGrid(data=data, resolution=RES)


def test_lattice_paths_never_cross_unknown_cells_nor_end_on_one():
    cm = inflate(unknown_gap_room())
    params = LatticeParams()
    planner = LatticePlanner(cm, params=params)
    start, goal = (0.5, 2.5, -math.pi / 2), (0.5, 0.5, -math.pi / 2)
    path = planner.plan(start, goal)
    check_lattice_path(cm, path, goal, params)  # every sampled point below INSCRIBED: not unknown
    r, c = cm.grid.world_to_cell(path.poses[:, 0], path.poses[:, 1])
    assert (cm.grid.data[r, c] != UNKNOWN).all()
    crossing = c[np.diff(np.sign(r - 30), prepend=np.sign(r[0] - 30)) != 0]
    assert len(crossing) and (crossing >= 45).all() and (crossing < 55).all()  # by the free gap
    with pytest.raises(GoalOccupied, match="unknown cell"):
        planner.plan(start, (0.45, 1.48, 0.0))  # in the unknown gap
    with pytest.raises(NoPathFound):
        LatticePlanner(inflate(unknown_gap_room(free_gap=False))).plan(start, goal)


def test_close_to_the_textbook_baseline_and_networkx_agrees_with_it():
    cm = inflate(small_maze())
    planner = LatticePlanner(cm)
    start, goal = (0.3, 2.6, -math.pi / 2), (2.7, 0.4, math.pi / 2)
    ours = planner.plan(start, goal)
    tb = baselines.textbook_lattice_astar(planner, start, goal)
    G, s, h, info = baselines.build_lattice_graph(planner, start, goal)
    nxr = baselines.networkx_lattice_astar(G, s, h, resolution=RES)
    assert not tb["timed_out"]
    assert ours.cost <= tb["cost"] * 1.02
    assert nxr["cost"] <= tb["cost"] * 1.02 and tb["cost"] <= nxr["cost"] * 1.02
    assert ours.expansions < tb["expansions"]


def _scipy_dijkstra16(w, rows, cols, goal):
    """Independent reference: the same 16-connected move set as a sparse graph, scipy's Dijkstra."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    W = w.reshape(rows, cols)
    free = np.isfinite(W)
    src, dst, cost = [], [], []
    for dr, dc in [(0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (1, -2), (2, 1), (2, -1)]:
        for r in range(rows):
            for c in range(cols):
                r2, c2 = r + dr, c + dc
                if not (0 <= r2 < rows and 0 <= c2 < cols) or not (free[r, c] and free[r2, c2]):
                    continue
                sr, sc = np.sign(dr), np.sign(dc)
                if abs(dr) == 1 and abs(dc) == 1:
                    crossed = [(r, c2), (r2, c)]
                elif abs(dc) == 2:
                    crossed = [(r, c + sc), (r2, c + sc)]
                elif abs(dr) == 2:
                    crossed = [(r + sr, c), (r + sr, c2)]
                else:
                    crossed = []
                if all(free[p] for p in crossed):
                    cst = math.hypot(dr, dc) * 0.5 * (W[r, c] + W[r2, c2])
                    src += [r * cols + c, r2 * cols + c2]
                    dst += [r2 * cols + c2, r * cols + c]
                    cost += [cst, cst]
    g = coo_matrix((cost, (src, dst)), shape=(rows * cols, rows * cols)).tocsr()
    return dijkstra(g, indices=goal)


def test_obstacle_heuristic_equals_an_independent_dijkstra_and_lazy_settling_changes_nothing():
    rng = np.random.default_rng(3)
    data = np.where(rng.random((40, 50)) < 0.006, OCCUPIED, 0).astype(np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = OCCUPIED
    cm = inflate(OccupancyGrid(data=data, resolution=RES))
    planner = LatticePlanner(cm)
    rows, cols = cm.grid.shape
    free = np.flatnonzero(np.isfinite(planner._w))
    goal = int(free[len(free) // 2])
    ref = _scipy_dijkstra16(planner._w, rows, cols, goal)
    ours = dijkstra16(planner._w, rows, cols, goal)
    assert (np.isfinite(ours) == np.isfinite(ref)).all() and np.isfinite(ours).sum() > 200
    np.testing.assert_allclose(ours[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-12)
    # settling only up to one cell: every value settled so far is already the final one
    dij = planner._dijkstra(goal)
    target = int(free[np.argsort(ref[free])[len(free) // 3]])
    dij.settle(planner._padded(target))
    part = dij.dist.reshape(rows + 4, cols + 4)[2:-2, 2:-2].ravel()
    settled = dij.flag.reshape(rows + 4, cols + 4)[2:-2, 2:-2].ravel() == 2
    assert settled[target] and 0 < settled.sum() < np.isfinite(ref).sum()
    np.testing.assert_array_equal(part[settled], ours[settled])
