"""Approach and Look in isolation against a fake robot on a real costmap and planners."""

from __future__ import annotations

import math

import py_trees
import pytest

from behaviours import keys
from behaviours.motion import Approach, ApproachParams, Look
from mission.testing import FakeRobot, drive, fresh_blackboard, services_for
from robot_api.geometry import wrap_angle

S = py_trees.common.Status




def make(goal, mode="coarse", pose=(1.0, 1.0, 0.0), params=None):
    bb = fresh_blackboard()
    robot = FakeRobot(pose=pose)
    services = services_for(robot)
    a = Approach("approach", lambda bb, s: goal, mode=mode, params=params)
    a.setup(robot=robot, services=services)
    return bb, robot, a


def test_coarse_approach_reaches_the_goal():
    bb, robot, a = make((4.5, 3.0, math.pi / 2))
    st = drive(bb, a, robot, 600)
    assert st[-1] == S.SUCCESS and all(s == S.RUNNING for s in st[:-1])
    x, y, yaw = robot.pose
    assert math.hypot(x - 4.5, y - 3.0) <= 0.10
    assert abs(wrap_angle(yaw - math.pi / 2)) <= math.radians(8)
    assert robot.cmd == (0.0, 0.0)


def test_fine_approach_ends_within_two_centimetres_and_two_degrees():
    goal = (3.0, 0.52, 0.0)  # 0.42 m from the south wall, right side to it
    bb, robot, a = make(goal, mode="fine", pose=(1.5, 2.5, 1.0))
    st = drive(bb, a, robot, 900)
    assert st[-1] == S.SUCCESS
    x, y, yaw = robot.pose
    assert math.hypot(x - goal[0], y - goal[1]) <= 0.02
    assert abs(wrap_angle(yaw - goal[2])) <= math.radians(2)


def test_unreachable_goal_fails_with_the_typed_reason():
    bb, robot, a = make((0.05, 0.05, 0.0))  # inside the wall
    st = drive(bb, a, robot, 5)
    assert st == [S.FAILURE]
    assert "GoalOccupied" in a.feedback_message
    bb, robot, a = make(None)
    assert drive(bb, a, robot, 5) == [S.FAILURE] and a.feedback_message.startswith("no goal")


def test_a_start_within_the_robot_radius_of_a_wall_drives_out_first_then_reaches_the_goal():
    from navigation.costmap import INSCRIBED
    from navigation.errors import StartOccupied

    start = (0.2, 2.0, 0.0)  # 0.15 m from the west wall's cells: inside the inscribed radius
    bb, robot, a = make((3.0, 2.0, 0.0), pose=start)
    cm = a.services.costmap()
    assert cm.cost_at(0.2, 2.0) >= INSCRIBED
    try:  # the planners themselves refuse such a start
        a.services.planner("grid").plan(start, (3.0, 2.0, 0.0))
        raise AssertionError("expected StartOccupied")
    except StartOccupied:
        pass
    st = drive(bb, a, robot, 600)
    assert st[-1] == S.SUCCESS
    assert math.hypot(robot.pose[0] - 3.0, robot.pose[1] - 2.0) <= 0.10
    assert any("start within the robot radius" in e for _, e in bb.get(keys.EVENTS))


def test_blocked_robot_climbs_the_recovery_ladder_then_fails():
    bb, robot, a = make((5.0, 3.0, 0.0), params=ApproachParams(no_progress=3.0))
    robot.blocked = True  # wheels turn, the base does not move
    st = drive(bb, a, robot, 2000)
    assert st[-1] == S.FAILURE and "every recovery" in a.feedback_message
    ladder = [e for _, e in bb.get(keys.EVENTS) if "recovery" in e]
    assert [e.split("recovery: ")[1] for e in ladder] == ["replan", "clear_costmap", "back_up", "spin", "wait"]
    # Nav2's TestAllFailure style: which recoveries ran, how often (each rung once, in order)
    from behaviours.recovery import counts
    assert counts(bb.get(keys.RECOVERIES)) == {"back_up": 1, "clear_costmap": 1, "replan": 1, "spin": 1, "wait": 1}
    assert [k for _, k, _ in bb.get(keys.RECOVERIES)] == ["replan", "clear_costmap", "back_up", "spin", "wait"]
    assert any(v < 0 for v, w in robot.cmds)  # it did try backing up


def test_preemption_stops_motion_and_terminates_once():
    bb, robot, a = make((5.0, 3.0, 0.0))
    calls = []
    orig = a.terminate
    a.terminate = lambda s: (calls.append(s), orig(s))
    drive(bb, a, robot, 20)
    assert robot.cmd != (0.0, 0.0)
    a.stop(S.INVALID)
    assert calls == [S.INVALID] and robot.cmd == (0.0, 0.0)


def test_look_turns_to_each_heading_and_holds_still():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 2.0, 0.0))
    look = Look("look", lambda bb: (math.pi / 2, math.pi, -math.pi / 2), dwell=0.5)
    look.setup(robot=robot)
    reached = []

    def note(i):
        if robot.cmd == (0.0, 0.0):
            reached.append(round(robot.pose[2], 1))

    st = drive(bb, look, robot, 400, note)
    assert st[-1] == S.SUCCESS
    for h in (math.pi / 2, math.pi, -math.pi / 2):
        assert any(abs(wrap_angle(r - h)) < 0.15 for r in reached)


def test_look_headings_leave_no_gap_wider_than_sixty_degrees():
    from behaviours.wander import fill_headings

    for given in [(), (0.3,), (0.0, 0.5), (1.0, -2.0, 2.5)]:
        hs = fill_headings(given, math.radians(60))
        assert all(any(abs(wrap_angle(g - h)) < 1e-9 for h in hs) for g in given)  # kept
        ang = sorted(h % (2 * math.pi) for h in hs)
        gaps = [b - a for a, b in zip(ang, ang[1:] + [ang[0] + 2 * math.pi])]
        assert max(gaps) <= math.radians(60) + 1e-9
        assert len(hs) <= len(given) + 6


def _look_until_held(bb, look, robot, heading_index):
    """Tick until the look holds still at its ``heading_index``-th heading."""
    for _ in range(400):
        bb.set(keys.POSE, robot.pose)
        look.tick_once()
        if look._i == heading_index and look._held is not None:
            return
        robot.step(0.1)
    raise AssertionError("the look never reached that heading")


def test_a_preempted_look_resumes_at_its_heading_under_the_same_key_and_restarts_under_another():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 2.0, 0.0))
    point = {"key": 7}
    heads = (math.pi / 2, math.pi, -math.pi / 2)
    look = Look("look", lambda bb: heads, dwell=0.5, resume=lambda bb: point["key"])
    look.setup(robot=robot)
    _look_until_held(bb, look, robot, 2)  # the first two headings seen
    look.stop(S.INVALID)
    assert robot.cmd == (0.0, 0.0)
    bb.set(keys.POSE, robot.pose)
    look.tick_once()  # started again for the same point: on at the third heading
    assert look._i == 2
    look.stop(S.INVALID)
    point["key"] = 8  # another point: all three again
    bb.set(keys.POSE, robot.pose)
    look.tick_once()
    assert look._i == 0
    st = drive(bb, look, robot, 400)
    assert st[-1] == S.SUCCESS
    bb.set(keys.POSE, robot.pose)
    look.tick_once()  # a finished look under the same key starts afresh
    assert look._i == 0


def test_an_old_obstacle_mark_is_cleared_when_no_path_is_left():
    # a laser mark walls the room in two (an obstacle seen a while ago, gone since): planning
    # fails, the approach clears the obstacle layer once (as Nav2 does) and plans again
    from behaviours.recovery import counts

    bb, robot, a = make((4.5, 2.0, 0.0))
    s = a.services
    r, c = s.grid.world_to_cell(3.0, 2.0)
    s.obstacles.marked[:, c - 1:c + 2] = True  # a full-height band of marks at x = 3 m
    s._dirty = True
    s.costmap(None)
    st = drive(bb, a, robot, 600)
    assert st[-1] == S.SUCCESS
    assert counts(bb.get(keys.RECOVERIES)) == {"clear_costmap": 1}
    assert not s.obstacles.marked.any()


def test_a_goal_on_an_obstacle_found_since_is_recomputed_on_the_current_costmap():
    # the goal function picks its pose from the costmap it sees: asked again after the first one
    # failed (a well found on it since), it gives a free one beside it
    from behaviours.recovery import counts

    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.0, 0.0))
    services = services_for(robot)
    calls = []

    def goal(bb, s):
        calls.append(s.costmap_version)
        at = s.costmap().nearest_clear(3.0, 2.0, clearance=0.28, radius=0.6) if len(calls) > 1 else (3.0, 2.0)
        return (at[0], at[1], 0.0)

    a = Approach("approach", goal)
    a.setup(robot=robot, services=services)
    services.mark_disc(3.05, 2.0, 0.13)  # the well, found after the goal was thought of
    st = drive(bb, a, robot, 600)
    assert st[-1] == S.SUCCESS and len(calls) == 2
    assert counts(bb.get(keys.RECOVERIES)) == {"alternative_goal": 1}
    assert math.hypot(robot.pose[0] - 3.05, robot.pose[1] - 2.0) >= 0.28 + 0.13 - 0.1


def test_with_a_ring_on_the_hook_the_approach_turns_gently_along_the_same_path():
    from behaviours.arm import TIP_REACH
    from behaviours.motion import CARRY_PUSH

    def run(ring):
        bb, robot, a = make((4.5, 3.0, math.pi / 2), pose=(1.0, 1.0, math.pi))  # a half turn first
        bb.set(keys.RING, ring)
        sent = []
        st = drive(bb, a, robot, 1500, on_tick=lambda i: sent.append(robot.cmd))
        return st, robot, sent

    st0, robot0, free = run(None)
    st1, robot1, laden = run("green")
    assert st0[-1] == S.SUCCESS and st1[-1] == S.SUCCESS
    push = lambda c: c[1] * (c[0] + c[1] * TIP_REACH)  # noqa: E731 - outward push at the tip, m/s^2
    assert max(push(c) for c in laden) <= CARRY_PUSH + 1e-9
    assert max(push(c) for c in free) > 4 * CARRY_PUSH  # unladen it turns hard
    assert len(st1) > len(st0)  # slower, the same goal
    assert math.hypot(robot1.pose[0] - 4.5, robot1.pose[1] - 3.0) <= 0.10


def test_a_look_holds_still_until_its_pairs_reached_the_detectors_at_most_twice_its_dwell():
    """Under camera faults a dwell's frames are dropped, frozen or late: the look waits for them
    (all but one of what the dwell takes at the standing rate: 3 in 0.8 s at 5 Hz), rather than
    leave a view the exploration will not count and must come back for."""
    def held_for(pairs_at):  # pairs_at(t_held) -> pairs the detectors had by then
        bb = fresh_blackboard()
        robot = FakeRobot(pose=(2.0, 2.0, 0.0))
        services = services_for(robot)
        look = Look("look", lambda bb: (0.0,), dwell=0.8)
        look.setup(robot=robot, services=services)
        times = []

        def camera(i):
            if robot.cmd == (0.0, 0.0):
                times.append(robot.now())
                while len(services.stand_frames) < pairs_at(times[-1] - times[0]):
                    services.stand_frames.append(tuple(robot.pose))

        st = drive(bb, look, robot, 100, camera)
        assert st[-1] == S.SUCCESS
        return times[-1] - times[0]

    assert held_for(lambda t: int(t / 0.2) + 1) == pytest.approx(0.8, abs=0.11)  # all came: the dwell
    assert held_for(lambda t: 1 + int(t >= 1.2) + int(t >= 1.3)) == pytest.approx(1.3, abs=0.11)  # waited
    assert held_for(lambda t: 0) == pytest.approx(1.6, abs=0.11)  # none came: twice the dwell
