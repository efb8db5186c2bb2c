"""Poses from visibility (``story.goals.visible_poses``): any free pose within the step's range,
with line of sight and within its angle, ranked; the fallbacks of every face and view goal.

The tree-level test is the case seen in a hand-drawn arena: a sighting whose every pose "in
front" is taken by furniture was set aside with "no goal (no candidate pose with clearance)".
"""

from __future__ import annotations

import math

import numpy as np
import py_trees

from behaviours import keys
from behaviours.recovery import counts
from mission.testing import FakeRobot, Obj, fresh_blackboard, services_for
from story import goals, looks as look_jobs
from navigation.grid import OccupancyGrid
from robot_api.platform import ROBOT_RADIUS

S = py_trees.common.Status
RES = 0.05


def _grid(*blocks):
    """The 6 x 4 m room of ``mission.testing.room_grid`` (walls at x = 0.1, 5.9 and y = 0.1, 3.9) with
    occupied rectangles ``(x0, y0, x1, y1)`` (m)."""
    d = np.zeros((80, 120), dtype=np.int8)
    d[:2, :] = d[-2:, :] = d[:, :2] = d[:, -2:] = 100
    g = OccupancyGrid(d.copy(), RES, (0.0, 0.0, 0.0))  # for its cell conversions
    for x0, y0, x1, y1 in blocks:
        r0, c0 = g.world_to_cell(x0, y1)
        r1, c1 = g.world_to_cell(x1, y0)
        d[r0:r1 + 1, c0:c1 + 1] = 100
    return OccupancyGrid(d, RES, (0.0, 0.0, 0.0))


#: A bench 1.6 m long and 0.4 m deep, 0.9 m in front of the north wall: it takes every pose
#: "in front" of a face at (3.0, 3.9) (0.8 to 1.3 m out, up to 40 degrees off).
BENCH = (2.2, 2.6, 3.8, 3.0)
FACE_XY, NORMAL = (3.0, 3.88), (0.0, -1.0)


def _services(grid, pose=(1.0, 1.2, 0.0)):
    robot = FakeRobot(pose=pose, grid=grid)
    return robot, services_for(robot)


def _off_normal(p, target=FACE_XY, normal=NORMAL):
    v = np.array(p[:2]) - np.array(target)
    return math.degrees(math.acos(float(np.dot(v, normal) / np.linalg.norm(v))))


def test_poses_keep_range_angle_clearance_and_line_of_sight():
    grid = _grid(BENCH)
    _, services = _services(grid)
    poses = goals.visible_poses(FACE_XY, NORMAL, services, (1.0, 1.2, 0.0), goals.VIEWING)
    assert 3 <= len(poses) <= goals.VIEWING.limit
    for x, y, yaw in poses:
        d = math.hypot(x - FACE_XY[0], y - FACE_XY[1])
        assert goals.VIEWING.near - 1e-6 <= d <= goals.VIEWING.far + 1e-6
        assert _off_normal((x, y)) <= math.degrees(goals.VIEWING.max_angle) + 1e-6
        assert services.clearance(x, y) >= ROBOT_RADIUS + goals.VIEWING.margin
        assert goals.line_of_sight(grid, [x], [y], *FACE_XY)[0]
        # facing the object
        assert abs(math.atan2(FACE_XY[1] - y, FACE_XY[0] - x) - yaw) < 1e-9
    # none behind the bench: a pose south of it has no line of sight through it
    assert not any(y < BENCH[1] and BENCH[0] < x < BENCH[2] for x, y, _ in poses)
    # ranked: the first is no more oblique or off the nominal distance than the last
    first, last = poses[0], poses[-1]
    cost = lambda p: abs(math.hypot(p[0] - FACE_XY[0], p[1] - FACE_XY[1]) - goals.VIEWING.nominal) \
        + math.radians(_off_normal(p)) / goals.VIEWING.max_angle
    assert cost(first) <= cost(last) + 0.05


def test_line_of_sight_is_cut_by_a_wall_but_not_by_the_objects_own_wall():
    grid = _grid((2.0, 1.0, 2.1, 3.0))  # a thin partition
    los = goals.line_of_sight(grid, [1.0, 2.5], [2.0, 2.0], 3.0, 3.88)
    assert los.tolist() == [False, True]


def test_without_a_normal_the_poses_go_all_around():
    grid = _grid()
    _, services = _services(grid, pose=(1.0, 1.0, 0.0))
    poses = goals.visible_poses((3.0, 2.0), None, services, (1.0, 1.0, 0.0), goals.VIEWING)
    bearings = {round(math.degrees(math.atan2(y - 2.0, x - 3.0)) / 90) % 4 for x, y, _ in poses}
    assert bearings == {0, 1, 2, 3}


def test_only_the_robots_own_free_space():
    # a closed box around the object's front: free inside, but not connected to the robot
    grid = _grid((2.0, 1.0, 2.1, 3.9), (2.0, 1.0, 4.0, 1.1), (3.9, 1.0, 4.0, 3.9))
    _, services = _services(grid, pose=(1.0, 1.0, 0.0))
    assert goals.visible_poses(FACE_XY, NORMAL, services, (1.0, 1.0, 0.0), goals.VIEWING) == []
    # from inside the box they are there
    assert goals.visible_poses(FACE_XY, NORMAL, services, (3.0, 2.0, 0.0), goals.VIEWING)


def test_face_poses_stay_within_hearing():
    grid = _grid(BENCH)
    _, services = _services(grid)
    face = Obj(1, "face", (*FACE_XY, 0.35), None, identity="anna")
    poses = goals.face_candidates(face, services, (1.0, 1.2, 0.0))
    assert poses  # the bench leaves room between it and the wall
    for x, y, _ in poses:
        assert math.hypot(x - FACE_XY[0], y - FACE_XY[1]) <= 1.0
        assert _off_normal((x, y)) <= 50.0


def test_a_sighting_with_no_pose_in_front_gets_an_oblique_or_farther_view():
    """Tree level (the look-closer job against the fake robot): every pose of the fixed rule in
    front of the sighting is on the bench; the job goes to a pose that sees it (here between the
    bench and the wall), looks, and the sighting is checked. No recovery fires: nothing is set aside, nothing is given up."""
    grid = _grid(BENCH)
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), grid=grid)
    services = services_for(robot)
    bb = fresh_blackboard()
    sighting = Obj(7, "face", (*FACE_XY, 0.35), None)
    # what the old fixed rule alone gave (0.8 to 1.3 m head-on, 1.0 m up to 40 degrees): nothing
    old = (1.0, 0.8, 1.3)
    assert goals.in_front_candidates(sighting, services, robot.pose,
                                     [(d, 0.0) for d in old] + [(old[0], a) for a in goals.VIEW_ANGLES[1:]],
                                     goals.VIEW_MARGIN) == []
    bb.set(keys.SIGHTINGS, [sighting])
    bb.set(keys.LOCALIZED, True)
    from story.btcpp import ReactiveSequence
    from story.nodes import LookCloser, OpenSighting

    job = ReactiveSequence("Check a sighting", children=[OpenSighting.create("Unconfirmed sighting?"),
                                                         LookCloser().expand()])
    tree = py_trees.trees.BehaviourTree(job)
    tree.setup(timeout=15, robot=robot, services=services)
    looked_from = []
    for _ in range(1200):
        bb.set(keys.POSE, robot.pose)
        tree.tick()
        if any("Look at it" == n.name and n.status == S.RUNNING for n in job.iterate()):
            looked_from.append(robot.pose)
        if 7 in bb.get(keys.CHECKED):
            break
        robot.step(0.1)
    assert 7 in bb.get(keys.CHECKED)
    assert looked_from, "it never looked"
    x, y, _ = looked_from[-1]
    d = math.hypot(x - FACE_XY[0], y - FACE_XY[1])
    # nearer, more oblique or farther than the old rule's poses (0.8 to 1.3 m, up to 40 degrees),
    # and within what the detectors confirm from (the coarse approach ends within 0.1 m)
    assert d < min(old) - 0.1 or _off_normal((x, y)) > 40.0 or d > max(old)
    assert goals.VIEWING.near - 0.1 <= d <= goals.VIEWING.far + 0.1
    assert _off_normal((x, y)) <= math.degrees(goals.VIEWING.max_angle) + 10.0
    assert goals.line_of_sight(grid, [x], [y], *FACE_XY)[0]
    assert not any("not looked at" in e for _, e in bb.get(keys.EVENTS))
    assert "set_aside" not in counts(bb.get(keys.RECOVERIES))


def test_a_sighting_whose_normal_points_into_its_wall_is_still_looked_at_from_the_room():
    """Seen once, a face's tracked approach can lie behind its wall (on the depot map: 0.5 m
    behind, "no goal (no candidate pose with clearance)" three times, then set aside). The view
    falls back to the static map's wall normal, then to all round: poses on the room's side."""
    grid = _grid()
    _, services = _services(grid)
    behind = Obj(12, "face", (FACE_XY[0], FACE_XY[1], 0.35), (FACE_XY[0], FACE_XY[1] + 0.5, -math.pi / 2),
                 identity="unknown")
    poses = goals.view_candidates(behind, services, (1.0, 1.2, 0.0))
    assert poses
    for x, y, _ in poses:
        assert y < 3.9 - ROBOT_RADIUS  # in the room, not behind the north wall
        assert _off_normal((x, y)) <= math.degrees(goals.VIEWING.max_angle) + 1.0


def test_a_ring_at_a_posts_edge_gets_pick_poses_from_the_surface_it_hangs_by():
    """A ring hung 8 cm off the end of a post, its normal along the post's face: the ray back
    along the normal misses the post and meets the wall 0.38 m behind, so every pick pose fell
    outside the arm's reach (turtlebot3_world seed 3: 'could not pick the yellow ring, no goal
    x9'). The nearest surface is the one it hangs by."""
    grid = _grid((1.8, 2.0, 2.0, 2.05), (1.0, 2.3, 3.0, 2.35))  # the post's end at x = 2.0; a wall behind
    robot, services = _services(grid, pose=(2.0, 1.2, 0.0))
    ring = (2.06, 1.94, 0.45)
    poses = goals.ring_candidates(ring, services, robot.pose, approach=(2.06, 1.5, math.pi))
    assert poses
    lo, hi = goals.pick_reach(services)
    for x, y, yaw in poses:
        assert lo <= math.hypot(x - ring[0], y - ring[1]) <= hi  # the tine reaches through the ring
        assert y < ring[1] and abs(x - ring[0]) < 0.01  # in front of it, right side to the post
