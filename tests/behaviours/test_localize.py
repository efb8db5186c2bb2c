"""Localize in isolation against a fake robot: tick by tick, budget, preemption."""

from __future__ import annotations

import math

import py_trees

from behaviours import keys
from behaviours.localize import Localize, LocalizeParams
from mission.testing import FakeRobot, fresh_blackboard

S = py_trees.common.Status


def run(bb, loc, robot, spread, n):
    out = []
    for _ in range(n):
        bb.set(keys.POSE, robot.pose)  # what Sense would write
        bb.set(keys.POSE_SPREAD, spread)
        loc.tick_once()
        out.append(loc.status)
        if loc.status != S.RUNNING:
            break
        robot.step(0.1)
    return out


def test_spins_a_full_turn_then_succeeds_when_converged():
    bb = fresh_blackboard()
    robot = FakeRobot()
    loc = Localize(params=LocalizeParams(omega=1.0, settle=0.3))
    loc.setup(robot=robot)
    statuses = run(bb, loc, robot, (0.02, math.radians(1), 1.0), 80)
    first_success = statuses.index(S.SUCCESS)
    assert first_success == len(statuses) - 1
    assert all(s == S.RUNNING for s in statuses[:first_success])
    assert 2 * math.pi / 1.0 / 0.1 <= first_success <= 2 * math.pi / 1.0 / 0.1 + 8  # one turn, then settle
    assert all(c == (0.0, 1.0) for c in robot.cmds[:60])  # it turned in place
    assert robot.cmds[-1] == (0.0, 0.0)
    assert bb.get(keys.LOCALIZED) is True


def test_keeps_turning_while_spread_and_fails_at_budget():
    bb = fresh_blackboard()
    robot = FakeRobot()
    loc = Localize(params=LocalizeParams(omega=1.0, budget=20.0, settle=0.3))
    loc.setup(robot=robot)
    statuses = run(bb, loc, robot, (0.5, math.radians(20), 0.4), 260)
    assert S.SUCCESS not in statuses
    k = statuses.index(S.FAILURE)
    assert k == len(statuses) - 1
    assert 200 <= k <= 202  # 20 s of simulated time
    assert "not converged" in loc.feedback_message
    assert robot.cmds[-1] == (0.0, 0.0) and bb.get(keys.LOCALIZED) is False


def test_preemption_stops_the_base_once():
    bb = fresh_blackboard()
    robot = FakeRobot()
    loc = Localize()
    loc.setup(robot=robot)
    calls = []
    original = loc.terminate
    loc.terminate = lambda s: (calls.append(s), original(s))
    run(bb, loc, robot, (0.5, 0.5, 0.5), 5)
    assert robot.cmd != (0.0, 0.0)
    loc.stop(S.INVALID)  # what a parent does on preemption
    assert calls == [S.INVALID]
    assert robot.cmd == (0.0, 0.0)
