"""Inflation against hand-computed costmap_2d values and a brute-force reference."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, InflationParams, inflate, inflation_costs
from navigation.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def dot_grid(n=31, res=0.05):
    data = np.zeros((n, n), dtype=np.int8)
    data[n // 2, n // 2] = OCCUPIED
    return OccupancyGrid(data=data, resolution=res)


def expected_cost(d, p=InflationParams()):
    if d == 0:
        return LETHAL
    if d <= p.robot_radius + 1e-9:
        return INSCRIBED
    if d <= p.inflation_radius + 1e-9:
        return int(math.floor(252 * math.exp(-p.cost_scaling_factor * (d - p.robot_radius))))
    return 0


def test_costs_along_a_row_from_a_single_obstacle():
    cm = inflate(dot_grid())
    row = cm.cost[15, 15:]
    # 0.05 m cells: 0..3 cells (<= 0.18 m) lethal/inscribed, then exp decay to 0.55 m, then 0
    assert row[0] == LETHAL
    assert list(row[1:4]) == [INSCRIBED] * 3
    assert row[4] == math.floor(252 * math.exp(-10 * 0.02))  # 206
    assert row[4] == 206
    assert row[11] == math.floor(252 * math.exp(-10 * (0.55 - 0.18)))
    assert list(row[12:]) == [0] * (len(row) - 12)
    assert cm.distance[15, 19] == pytest.approx(0.2)


def test_matches_brute_force_reference_on_random_grid():
    rng = np.random.default_rng(7)
    data = np.where(rng.random((17, 23)) < 0.05, OCCUPIED, FREE).astype(np.int8)
    grid = OccupancyGrid(data=data, resolution=0.05)
    params = InflationParams(robot_radius=0.1, inflation_radius=0.3, cost_scaling_factor=5.0)
    cm = inflate(grid, params=params)
    obs = np.argwhere(data == OCCUPIED)
    for r in range(17):
        for c in range(23):
            d = 0.05 * np.hypot(obs[:, 0] - r, obs[:, 1] - c).min()
            assert cm.cost[r, c] == expected_cost(d, params), (r, c, d)


def test_unknown_cells_are_no_information_and_never_inflated_or_free_when_untracked():
    data = np.zeros((11, 11), dtype=np.int8)
    data[5, 5] = UNKNOWN
    grid = OccupancyGrid(data=data, resolution=0.05)
    cm = inflate(grid)
    assert cm.cost[5, 5] == NO_INFORMATION == 255
    assert np.count_nonzero(cm.cost) == 1  # its neighbours are not inflated by it
    assert not cm.traversable()[5, 5] and cm.traversable().sum() == 11 * 11 - 1
    x, y = grid.cell_to_world(5, 5)
    assert cm.clearance_at(x, y) == 0.0 and cm.clearance_at(*grid.cell_to_world(5, 6)) == math.inf
    free = inflate(grid, params=InflationParams(track_unknown_space=False))
    assert free.cost.max() == 0


UNKNOWN_INSIDE = """\
################
#..............#
#..............#
#..............#
#..............#
#..............#
#......??......#
#......??......#
#..............#
#..............#
#...........????
#...........????
#...........????
################"""


def test_cells_beside_unknown_cells_cost_what_the_walls_alone_give():
    grid = OccupancyGrid.from_rows(UNKNOWN_INSIDE, resolution=0.05)
    params = InflationParams(robot_radius=0.05, inflation_radius=0.2, cost_scaling_factor=5.0)
    cm = inflate(grid, params=params)
    occ = np.argwhere(grid.data == OCCUPIED)
    for r in range(grid.rows):
        for c in range(grid.cols):
            d = 0.05 * np.hypot(occ[:, 0] - r, occ[:, 1] - c).min()
            want = NO_INFORMATION if grid.data[r, c] == UNKNOWN else expected_cost(d, params)
            assert cm.cost[r, c] == want, (r, c)
            assert cm.distance[r, c] == pytest.approx(d)
    assert cm.cost[6, 6] == cm.cost[5, 7] == cm.cost[8, 8] == 0  # beside unknown cells, >= 0.25 m from the walls


def test_nearest_clear_and_clearance_refuse_unknown_cells():
    grid = OccupancyGrid.from_rows(["." * 9] * 4 + ["....?...."] + ["." * 9] * 4, resolution=0.1)
    cm = inflate(grid)
    x, y = grid.cell_to_world(4, 4)  # far from any wall: only its being unknown refuses it
    assert cm.distance[4, 4] == math.inf and cm.clearance_at(x, y) == 0.0
    got = cm.nearest_clear(x, y, clearance=0.1, radius=0.5)
    assert got is not None and got != (x, y) and math.hypot(got[0] - x, got[1] - y) == pytest.approx(0.1)
    assert cm.cost[grid.world_to_cell(*got)] == 0
    assert cm.nearest_clear(x, y, clearance=0.1, radius=0.05) is None


def test_no_obstacles_means_zero_cost_and_infinite_distance():
    grid = OccupancyGrid(data=np.zeros((4, 5), dtype=np.int8), resolution=0.1)
    cm = inflate(grid)
    assert cm.cost.max() == 0 and np.isinf(cm.distance).all()


def test_cost_at_world_point_and_outside():
    grid = OccupancyGrid.from_rows(["....", ".#..", "...."], resolution=1.0, origin=(10.0, 20.0, 0.0))
    cm = inflate(grid, params=InflationParams(robot_radius=0.5, inflation_radius=1.0))
    assert cm.cost_at(11.5, 21.5) == LETHAL  # row 1, col 1
    assert cm.cost_at(-5.0, 0.0) == LETHAL   # outside the grid


def test_parameters_are_validated_and_frozen():
    with pytest.raises(ValueError, match="inflation_radius"):
        InflationParams(robot_radius=0.3, inflation_radius=0.2)
    p = InflationParams()
    with pytest.raises(AttributeError):
        p.robot_radius = 0.3  # type: ignore[misc]
    assert (p.robot_radius, p.inflation_radius, p.cost_scaling_factor) == (0.18, 0.55, 10.0)
    assert p.track_unknown_space


def test_nearest_clear_point_against_a_brute_force_search():
    rng = np.random.default_rng(3)
    data = np.zeros((40, 40), dtype=np.int8)
    data[rng.random((40, 40)) < 0.08] = OCCUPIED
    g = OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0))
    cm = inflate(g)
    rows, cols = np.mgrid[0:40, 0:40]
    wx, wy = g.cell_to_world(rows.ravel(), cols.ravel())
    dist = cm.distance.ravel()
    for _ in range(30):
        x, y = rng.uniform(0.2, 1.8, 2)
        got = cm.nearest_clear(x, y, clearance=0.12, radius=0.4)
        r0, c0 = g.world_to_cell(x, y)
        if cm.distance[r0, c0] >= 0.12:
            assert got == (x, y)
            continue
        d = np.hypot(wx - x, wy - y)
        ok = (dist >= 0.12) & (d <= 0.4)
        if not ok.any():
            assert got is None
            continue
        assert got is not None
        assert cm.distance[g.world_to_cell(*got)] >= 0.12
        assert math.hypot(got[0] - x, got[1] - y) == pytest.approx(d[ok].min())


# ------------------------------------------------------- the arenas: unknown space behind walls


def _worlds(tmp_path):
    from sim.assets import default_world_path
    from sim.generator import generate_world
    from sim.world_file import load_world

    paths = [default_world_path(), *sorted(Path(__file__).resolve().parents[2].glob("worlds/*/world.yaml"))]
    paths += [generate_world(seed, tmp_path / f"seed{seed}") for seed in (0, 1, 2)]
    return [(str(p), load_world(p).grid) for p in paths]


def test_walled_arenas_cost_the_same_as_when_unknown_cells_were_inflated(tmp_path):
    """The bundled world, the example worlds and generated ones: walls close the arena off from
    the unknown space around it, so every known cell costs (and is as far from an obstacle as)
    when unknown cells were inflated as lethal ones (the costmap before NO_INFORMATION); only the
    unknown cells change, from LETHAL to NO_INFORMATION, and stay untraversable."""
    from scipy import ndimage

    worlds = _worlds(tmp_path)
    assert len(worlds) >= 7
    params = InflationParams()
    for name, grid in worlds:
        unknown = grid.data == UNKNOWN
        assert unknown.any(), name  # the space outside the arena
        old_distance = ndimage.distance_transform_edt(~(grid.occupied | unknown), sampling=grid.resolution)
        old_cost = inflation_costs(old_distance, params=params)
        cm = inflate(grid, params=params)
        np.testing.assert_array_equal(cm.cost[~unknown], old_cost[~unknown], err_msg=name)
        np.testing.assert_array_equal(cm.distance[~unknown], old_distance[~unknown], err_msg=name)
        assert (old_cost[unknown] == LETHAL).all() and (cm.cost[unknown] == NO_INFORMATION).all()
        np.testing.assert_array_equal(cm.traversable(), old_cost < INSCRIBED, err_msg=name)


MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"


@pytest.mark.skipif(not (MAPS / "willow_garage.yaml").is_file(), reason="shared maps not present")
@pytest.mark.parametrize("name", ["turtlebot3_world", "willow_garage"])
def test_plans_on_real_maps_exist_and_keep_off_unknown_cells(name):
    """The planner bench's tasks on the ROS maps, whose unknown space is open to the known (gaps,
    unexplored rooms): both planners still find their paths, and no pose or segment of them
    touches an unknown cell."""
    from mission.bench.planners import MAP_TASKS
    from navigation.lattice import LatticePlanner
    from navigation.planner2d import GridPlanner
    from path_checkers import assert_path_clear, cells_along

    grid = OccupancyGrid.from_map_server(MAPS / f"{name}.yaml")
    cm = inflate(grid)
    assert (cm.cost[grid.data == UNKNOWN] == NO_INFORMATION).all()
    start, goal = MAP_TASKS[name]
    for planner in (GridPlanner(cm), LatticePlanner(cm)):
        poses = planner.plan(start, goal).poses
        assert_path_clear(cm, poses)
        for a, b in zip(poses[:-1], poses[1:]):
            r, c = cells_along(grid, a, b)
            assert not (grid.data[r, c] == UNKNOWN).any(), (planner.name, a, b)
