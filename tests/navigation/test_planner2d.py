"""Grid A* on tiny literal maps: clear paths, smoothing, typed failures, budgets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.costmap import InflationParams, inflate
from navigation.errors import GoalOccupied, NoPathFound, PlanningTimedOut, StartOccupied
from navigation.grid import OccupancyGrid
from navigation.planner2d import GridPlanner, GridPlannerParams
from navigation.planning import Planner
from path_checkers import assert_path_clear

# 1 m cells, robot radius 0.5 m: inscribed = the 8 neighbours' centres at 1 m are outside it,
# so only obstacle cells are untraversable; inflation_radius 0.5 leaves no soft cost.
PARAMS = InflationParams(robot_radius=0.5, inflation_radius=0.5)

WALL_WITH_GAP = """\
##########
#........#
#........#
#####.####
#........#
#........#
##########"""

TWO_ROOMS = """\
#######
#..#..#
#..#..#
#######"""


def planner(rows, **kw):
    grid = OccupancyGrid.from_rows(rows, resolution=1.0)
    cm = inflate(grid, params=PARAMS)
    return cm, GridPlanner(cm, params=GridPlannerParams(**kw))


def test_is_a_planner():
    assert isinstance(planner(TWO_ROOMS)[1], Planner)


def test_path_goes_through_the_gap_and_stays_clear():
    cm, p = planner(WALL_WITH_GAP)
    start, goal = (1.5, 5.5, 0.0), (8.5, 1.5, 0.0)  # top-left room to bottom-right room
    path = p.plan(start, goal)
    assert tuple(path.poses[0, :2]) == pytest.approx(start[:2])
    assert tuple(path.poses[-1]) == pytest.approx(goal)
    assert_path_clear(cm, path.poses)
    gap_row = 3  # the only free cell of row 3 is column 5
    r, c = cm.grid.world_to_cell(path.poses[:, 0], path.poses[:, 1])
    assert any(rr == gap_row and cc == 5 for rr, cc in zip(r, c)) or len(path) >= 3
    assert path.cost >= math.hypot(7, 4) and path.expansions > 0


def test_unsmoothed_path_is_8_connected_cell_centres():
    cm, p = planner(WALL_WITH_GAP, smooth=False)
    path = p.plan((1.5, 5.5, 0.0), (8.5, 1.5, 0.0))
    steps = np.abs(np.diff(path.poses[1:-1, :2], axis=0))
    assert ((steps == 0) | (steps == 1)).all() and (steps.sum(axis=1) > 0).all()
    assert_path_clear(cm, path.poses)


def test_smoothing_gives_a_straight_line_in_open_space():
    grid = OccupancyGrid(data=np.zeros((40, 40), dtype=np.int8), resolution=0.05)
    cm = inflate(grid)
    path = GridPlanner(cm).plan((0.3, 0.3, 0.0), (1.7, 1.2, 0.0))
    assert len(path) == 2
    assert path.cost == pytest.approx(math.hypot(1.4, 0.9), rel=1e-6)


def test_cost_aware_path_keeps_off_the_wall_when_it_can():
    rows = ["#" * 30] + ["#" + "." * 28 + "#"] * 12 + ["#" * 30]
    grid = OccupancyGrid.from_rows(rows, resolution=0.05)
    cm = inflate(grid, params=InflationParams(robot_radius=0.05, inflation_radius=0.3))
    path = GridPlanner(cm).plan((0.125, 0.325, 0.0), (1.375, 0.325, 0.0))
    r, _ = grid.world_to_cell(path.poses[:, 0], path.poses[:, 1])
    assert_path_clear(cm, path.poses)
    assert abs(np.mean(r) - 6.5) <= 1.0  # near the middle row of the corridor


def test_typed_failures():
    cm, p = planner(TWO_ROOMS)
    with pytest.raises(StartOccupied):
        p.plan((0.5, 0.5, 0.0), (1.5, 1.5, 0.0))
    with pytest.raises(GoalOccupied):
        p.plan((1.5, 1.5, 0.0), (3.5, 1.5, 0.0))
    with pytest.raises(GoalOccupied):
        p.plan((1.5, 1.5, 0.0), (30.0, 1.5, 0.0))  # outside the map
    with pytest.raises(NoPathFound):
        p.plan((1.5, 1.5, 0.0), (4.5, 1.5, 0.0))
    cm, p = planner(WALL_WITH_GAP, max_expansions=3)
    with pytest.raises(PlanningTimedOut):
        p.plan((1.5, 5.5, 0.0), (8.5, 1.5, 0.0))


# the short way from the top room to the bottom one is an unknown gap (cols 1-2), the long way a
# free one (col 9)
UNKNOWN_GAP = """\
###########
#.........#
#.........#
#??######.#
#.........#
#.........#
###########"""


def _unknown_cells_on(cm, poses):
    from path_checkers import cells_along

    r, c = zip(*(cells_along(cm.grid, a, b) for a, b in zip(poses[:-1], poses[1:])))
    r, c = np.concatenate(r), np.concatenate(c)
    return int((cm.grid.data[r, c] == -1).sum())


@pytest.mark.parametrize("smooth", [True, False])
def test_paths_never_cross_unknown_cells_nor_end_on_one(smooth):
    cm, p = planner(UNKNOWN_GAP, smooth=smooth)
    assert cm.cost[3, 1] == cm.cost[3, 2] == 255 and cm.cost[2, 1] == cm.cost[4, 2] == 0  # not inflated
    start, goal = (1.5, 5.5, 0.0), (1.5, 1.5, 0.0)
    path = p.plan(start, goal)
    assert_path_clear(cm, path.poses)
    assert _unknown_cells_on(cm, path.poses) == 0
    assert path.cost > 2 * 8  # round by the free gap at column 9, not 4 m through the unknown one
    with pytest.raises(GoalOccupied, match="unknown cell"):
        p.plan(start, (1.5, 3.5, 0.0))
    with pytest.raises(StartOccupied, match="unknown cell"):
        p.plan((2.5, 3.5, 0.0), goal)
    cm, p = planner(UNKNOWN_GAP.replace("#.#", "###"), smooth=smooth)  # the free gap walled up
    with pytest.raises(NoPathFound):
        p.plan(start, goal)
