"""Wander in isolation against a fake robot on a real costmap and planners: the points in order,
a look at each, preemption and resumption, points moved off new obstacles or skipped."""

from __future__ import annotations

import math

import py_trees

from behaviours import keys
from behaviours.wander import POINT_CLEARANCE, wander_subtree
from mission.testing import FakeRobot, drive, fresh_blackboard, services_for
from navigation.exploration import ExplorationPoint, Tour
from robot_api.geometry import wrap_angle

S = py_trees.common.Status


def tour(*points):
    pts = tuple(ExplorationPoint(x, y, tuple(h), covers=1) for x, y, h in points)
    return Tour(points=pts, wall_cells=len(pts), covered=len(pts), length=0.0)


def make(points, pose=(1.0, 1.0, 0.0)):
    bb = fresh_blackboard()
    robot = FakeRobot(pose=pose)
    services = services_for(robot)
    w = wander_subtree()
    for node in w.iterate():
        node.setup(robot=robot, services=services)
    bb.set(keys.EXPLORE_TOUR, tour(*points))
    return bb, robot, services, w


def looking(w):
    tip = w.tip()
    return tip is not None and tip.name == "Look around"


def run(bb, robot, w, n, on_tick=None):
    """Until the exploration is over (every point visited: FAILURE hands over)."""
    return drive(bb, w, robot, n, on_tick, done=lambda st: bool(bb.get(keys.EXPLORED)) and st == S.FAILURE)


def run_noting_visits(bb, robot, w, n=8000):
    """Run the exploration to its end; the points (x, y) it looked around at, in order."""
    visited = []
    from behaviours.wander import TrackViews

    services = next(n for n in w.iterate() if isinstance(n, TrackViews)).services

    def note(i):
        if robot.cmd == (0.0, 0.0):  # the camera's pairs standing, as ObjectsFromRgbd records them
            services.stand_frames.append(tuple(robot.pose))
        if looking(w):
            p = bb.get(keys.EXPLORE_TOUR).points[bb.get(keys.EXPLORE_INDEX)]
            if not visited or visited[-1] != (p.x, p.y):
                visited.append((p.x, p.y))

    run(bb, robot, w, n, note)
    return visited


POINTS = ((2.0, 1.0, (0.0, math.pi / 2)), (4.5, 1.2, (math.pi,)), (4.5, 3.0, (-math.pi / 2,)))


def test_visits_the_points_in_order_and_looks_around_at_each():
    bb, robot, services, w = make(POINTS)
    seen = []  # (index, pose) at every tick spent looking

    def note(i):
        if looking(w):
            seen.append((bb.get(keys.EXPLORE_INDEX), robot.pose, robot.cmd == (0.0, 0.0)))

    st = run(bb, robot, w, 3000, note)
    assert st[-1] == S.FAILURE and bb.get(keys.EXPLORED)  # all visited: FAILURE hands over
    assert bb.get(keys.EXPLORE_INDEX) == 3
    order = [i for k, (i, _, _) in enumerate(seen) if k == 0 or seen[k - 1][0] != i]
    assert order == [0, 1, 2]
    for i, (x, y, given) in enumerate(POINTS):
        poses = [p for j, p, _ in seen if j == i]
        assert all(math.hypot(p[0] - x, p[1] - y) <= 0.12 for p in poses)  # looked from the point itself
        held = sorted(p[2] % (2 * math.pi) for j, p, still in seen if j == i and still)
        for g in given:  # the point's own headings were held still
            assert any(abs(wrap_angle(g - a)) <= math.radians(8) for a in held)
        # all around: held headings at most 60 degrees apart (the look fills the gaps), give or
        # take the heading tolerance at either end; the camera is 77 degrees wide
        gaps = [b - a for a, b in zip(held, held[1:] + [held[0] + 2 * math.pi])]
        assert max(gaps) <= math.radians(60 + 2 * 7)
    assert robot.cmd == (0.0, 0.0)


def test_preempted_it_stops_and_resumes_at_the_same_point_and_heading():
    bb, robot, services, w = make(POINTS)
    for _ in range(3000):  # until it has looked at some headings of the second point
        bb.set(keys.POSE, robot.pose)
        w.tick_once()
        look = next(n for n in w.iterate() if n.name == "Look around")
        if bb.get(keys.EXPLORE_INDEX) == 1 and looking(w) and look._i >= 2:
            break
        robot.step(0.1)
    heading_at = look._i
    w.stop(S.INVALID)  # a job of higher priority takes over
    assert robot.cmd == (0.0, 0.0) and w.status == S.INVALID
    robot.pose = (1.0, 3.0, 0.0)  # it drove elsewhere meanwhile
    starts = []

    def note(i):
        if looking(w) and not starts:
            starts.append((bb.get(keys.EXPLORE_INDEX), robot.pose, look._i))

    run(bb, robot, w, 3000, note)
    index, pose, i = starts[0]
    assert index == 1 and math.hypot(pose[0] - 4.5, pose[1] - 1.2) <= 0.12  # back to that point first
    assert i == heading_at  # and on from the heading it was at
    assert bb.get(keys.EXPLORED)


def test_a_point_on_a_new_obstacle_moves_off_it_and_an_unreachable_one_is_skipped():
    pts = ((2.0, 1.0, (0.0,)), (3.0, 2.0, (0.0,)), (4.5, 1.2, (math.pi,)))
    bb, robot, services, w = make(pts)
    services.mark_disc(3.05, 2.0, 0.13)  # a well found beside the second point
    cm = services.costmap()
    assert cm.cost_at(3.0, 2.0) >= 253  # the point itself is now within the robot radius of it
    looked = {}

    def note(i):
        if looking(w):
            looked.setdefault(bb.get(keys.EXPLORE_INDEX), robot.pose)

    run(bb, robot, w, 3000, note)
    p = looked[1]
    assert 0.0 < math.hypot(p[0] - 3.0, p[1] - 2.0) <= 0.6 + 0.12  # moved off, nearby
    assert math.hypot(p[0] - 3.05, p[1] - 2.0) >= POINT_CLEARANCE + 0.13 - 0.12

    bb, robot, services, w = make(pts)
    for x in (2.6, 3.0, 3.4):  # the second point buried under obstacles well beyond the shift
        for y in (1.6, 2.0, 2.4):
            services.mark_disc(x, y, 0.35)
    looked = {}
    run(bb, robot, w, 3000, note)
    assert set(looked) == {0, 2}  # no look at the skipped point (not from wherever the robot stopped)
    assert any("exploration point 2 skipped" in e for _, e in bb.get(keys.EVENTS))
    assert bb.get(keys.EXPLORED)


def test_a_skipped_point_comes_again_at_the_end_of_the_tour_once():
    from behaviours.recovery import counts

    pts = ((2.0, 1.0, (0.0,)), (3.0, 2.0, (0.0,)), (4.5, 1.2, (math.pi,)))
    bb, robot, services, w = make(pts)
    for x in (2.6, 3.0, 3.4):  # the second point buried under obstacles (a box, say)
        for y in (1.6, 2.0, 2.4):
            services.mark_disc(x, y, 0.35)
    looked = []
    cleared = []

    def note(i):
        if looking(w) and (not looked or looked[-1] != bb.get(keys.EXPLORE_INDEX)):
            looked.append(bb.get(keys.EXPLORE_INDEX))
        if bb.get(keys.EXPLORE_INDEX) == 3 and not cleared:  # the tour's end: the box has gone
            services.wells[:] = False
            services._dirty = True
            cleared.append(robot.t)

    run(bb, robot, w, 5000, note)
    assert looked == [0, 2, 3]  # point 2 skipped, then visited as the tour's fourth point
    t = bb.get(keys.EXPLORE_TOUR)
    assert len(t.points) == 4 and (t.points[3].x, t.points[3].y) == (3.0, 2.0)
    assert counts(bb.get(keys.RECOVERIES)).get("retry_later") == 1
    assert bb.get(keys.EXPLORED)

    bb, robot, services, w = make(pts)  # still buried at the end: skipped twice, then left
    for x in (2.6, 3.0, 3.4):
        for y in (1.6, 2.0, 2.4):
            services.mark_disc(x, y, 0.35)
    run(bb, robot, w, 5000)
    skips = [e for _, e in bb.get(keys.EVENTS) if "skipped" in e]
    assert len(skips) == 2 and "comes again" in skips[0] and "comes again" not in skips[1]
    assert bb.get(keys.EXPLORED) and len(bb.get(keys.EXPLORE_TOUR).points) == 4


def test_points_whose_walls_the_camera_saw_are_not_visited_and_the_views_are_logged_standing():
    from behaviours.wander import TrackViews

    bb, robot, services, w = make(())
    bb.set(keys.EXPLORE_TOUR, None)  # the tour from the static map (the planner's targets with it)
    bb.set(keys.LOCALIZED, True)
    bb.set(keys.POSE, robot.pose)
    w.tick_once()
    tour = bb.get(keys.EXPLORE_TOUR)
    assert len(tour.points) >= 2 and tour.extra["expected_time_s"] > 0
    far = max(tour.points[1:], key=lambda q: math.hypot(q.x - robot.pose[0], q.y - robot.pose[1]))
    log = next(n for n in w.iterate() if isinstance(n, TrackViews)).log
    n0 = len(log.poses)
    for h in far.headings:  # the camera stood there and looked (say, on the story's errand)
        log.note((far.x, far.y, h), still=True)
    log.note((far.x + 0.5, far.y, 0.0), still=False)  # frames are credited standing only
    assert len(log.poses) == n0 + len(far.headings)
    visited = run_noting_visits(bb, robot, w)
    assert bb.get(keys.EXPLORED)
    assert (far.x, far.y) not in visited and len(visited) < len(tour.points)
    assert any("re-planned" in e and "seen already" in e for _, e in bb.get(keys.EVENTS))
    assert len(log.poses) > n0 + len(far.headings)  # the robot's own looks, standing, were logged


def test_frames_while_driving_are_logged_only_where_the_camera_streams_moving_and_credited_in_the_re_plan():
    from behaviours.wander import TrackViews, ViewLog

    log = ViewLog()
    log.note((0.0, 0.0, 0.0), still=False, steady=True)
    assert len(log.moving) == 0  # a camera that does not stream moving took no frame
    log.moving_frames = True
    for i in range(9):  # driving straight along x, 10 cm a tick: a frame every 0.15 m at most
        log.note((0.1 * i, 0.0, 0.0), still=False, steady=True)
    log.note((1.2, 0.0, 0.5), still=False, steady=False)  # turning fast: the pair would not register
    assert [round(p[0], 2) for p in log.moving] == [0.0, 0.2, 0.4, 0.6, 0.8]
    assert len(log.poses) == 0

    # in the tree: NextPoint turns the log's moving frames on from the robot's parameters; a point
    # whose walls the camera saw while driving past keeps only what frames while driving do not
    # find (rings: RING_VIEW.moving), and still comes
    bb, robot, services, w = make(())
    from behaviours.wander import NextPoint
    from behaviours.params import RobotParams
    nxt = next(n for n in w.iterate() if isinstance(n, NextPoint))
    nxt.take_params(RobotParams())
    log = next(n for n in w.iterate() if isinstance(n, TrackViews)).log
    assert log.moving_frames and nxt.drive_credit
    bb.set(keys.EXPLORE_TOUR, None)
    bb.set(keys.LOCALIZED, True)
    bb.set(keys.POSE, robot.pose)
    w.tick_once()
    tour = bb.get(keys.EXPLORE_TOUR)
    far = max(tour.points[1:], key=lambda q: math.hypot(q.x - robot.pose[0], q.y - robot.pose[1]))
    for h in far.headings:  # frames taken while driving through the point, facing each look
        for k in range(-3, 4):
            log.moving.append((far.x + 0.03 * k * math.cos(h), far.y + 0.03 * k * math.sin(h), h))
    visited = run_noting_visits(bb, robot, w)
    assert bb.get(keys.EXPLORED)
    assert (far.x, far.y) in visited
    t = bb.get(keys.EXPLORE_TOUR)
    q = next(q for q in t.points if (q.x, q.y) == (far.x, far.y))
    names = t.extra["targets"].names
    after = [names[k] for k in t.extra["targets"].kind[q.targets]]
    before = [names[k] for k in t.extra["targets"].kind[far.targets]]
    # a ring needs the camera standing (only the robot's own looks at the start saw any of these)
    assert after.count("rings") >= 0.9 * before.count("rings") > 0
    assert after.count("faces") < before.count("faces") // 2  # the frames while driving saw its faces' walls


def test_a_tour_is_weighed_against_the_time_left_and_the_points_that_see_least_go_last():
    bb, robot, services, w = make(())
    bb.set(keys.EXPLORE_TOUR, None)
    bb.set(keys.LOCALIZED, True)
    bb.set(keys.POSE, robot.pose)
    w.tick_once()
    full = bb.get(keys.EXPLORE_TOUR)
    assert "s left" not in bb.get(keys.EVENTS)[-1][1]  # no deadline: nothing weighed
    expected = full.extra["expected_time_s"]
    reserve = next(n for n in w.iterate() if hasattr(n, "_fit")).params.time_reserve

    bb2, robot2, _, w2 = make(())
    bb2.set(keys.EXPLORE_TOUR, None)
    bb2.set(keys.LOCALIZED, True)
    bb2.set(keys.POSE, robot2.pose)
    bb2.set(keys.DEADLINE, robot2.now() + reserve + 0.5 * expected)  # half the tour's time left
    w2.tick_once()
    fitted = bb2.get(keys.EXPLORE_TOUR)
    assert sorted((q.x, q.y) for q in fitted.points) == sorted((q.x, q.y) for q in full.points)  # none dropped
    moved = fitted.extra["moved_for_time"]
    assert 0 < moved < len(full.points)
    event = bb2.get(keys.EVENTS)[-1][1]
    assert "s left" in event and "see least go last" in event
    first, last = fitted.points[:-moved], fitted.points[-moved:]
    assert max(q.covers for q in last) <= min(q.covers for q in first)  # what sees most comes first


def test_a_look_counts_only_where_its_pairs_reached_the_detectors():
    """Under camera faults a look whose pairs were dropped or spoiled had counted as seen: the
    views logged come from the pairs ObjectsFromRgbd really had (fresh seed 3001 under --faults
    moderate: 2 pairs at a stop in front of the red well, both missed it, never seen again)."""
    from behaviours.wander import TrackViews

    bb, robot, services, w = make(())
    tv = next(n for n in w.iterate() if isinstance(n, TrackViews))
    bb.set(keys.LOCALIZED, True)
    bb.set(keys.POSE, robot.pose)
    services.stand_frames.extend([(2.0, 1.0, 0.0), (2.0, 1.0, 0.001)])  # two pairs at one look
    tv.tick_once()
    assert tv.log.poses == []
    services.stand_frames.append((2.01, 1.0, 0.0))  # the third
    services.stand_frames.extend([(3.0, 1.0, 0.0), (3.0, 1.0, 0.0)])  # another look, two pairs
    tv.tick_once()
    assert tv.log.poses == [(2.0, 1.0, 0.0)]
    tv.log.moving_frames = True
    services.drive_frames.extend([(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.2, 0.0, 0.0)])  # one per 0.15 m
    tv.tick_once()
    assert tv.log.moving == [(0.0, 0.0, 0.0), (0.2, 0.0, 0.0)]
