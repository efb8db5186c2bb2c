"""Localize's spaced retries and the mission tree's localize job against a fake robot: a failed
attempt waits standing still and tries again (from global particles), the lower jobs never run
meanwhile, and only when every attempt failed does the mission fail, naming what was tried."""

from __future__ import annotations

import math

import py_trees

from behaviours import keys
from behaviours.localize import Localize, LocalizeParams
from mission.testing import FakeRobot, fresh_blackboard

S = py_trees.common.Status
SPREAD = (0.5, math.radians(20), 0.4)  # never converges


class GlobalCounter:
    """Stands in for the particle filter where Localize escalates to global particles."""

    def __init__(self):
        self.global_inits = 0
        self.recovery = False

    def initialise_global(self):
        self.global_inits += 1


class Services:
    def __init__(self):
        self.pf = GlobalCounter()


def test_a_failed_attempt_is_retried_after_a_pause_standing_still_then_fails_naming_what_was_tried():
    bb = fresh_blackboard()
    robot = FakeRobot()
    services = Services()
    loc = Localize(params=LocalizeParams(omega=1.0, budget=10.0, settle=0.3, attempts=3, retry_delay=3.0))
    loc.setup(robot=robot, services=services)
    statuses, cmds = [], []
    for _ in range(500):
        bb.set(keys.POSE, robot.pose)
        bb.set(keys.POSE_SPREAD, SPREAD)
        loc.tick_once()
        statuses.append(loc.status)
        cmds.append(robot.cmd)
        if loc.status != S.RUNNING:
            break
        robot.step(0.1)
    assert statuses[-1] == S.FAILURE and S.SUCCESS not in statuses
    assert 3 * 10.0 + 2 * 3.0 <= robot.t <= 3 * 10.0 + 2 * 3.0 + 1.0  # three attempts, two pauses
    # two pauses of 3 s standing still, between three spells of turning
    spells, last = [], None
    for c in cmds:
        state = "turn" if c[1] != 0.0 else "still"
        if state != last:
            spells.append([state, 0])
            last = state
        spells[-1][1] += 1
    pauses = [n for s, n in spells if s == "still" and n >= 10]  # (a settle after each turn is 3 ticks)
    assert pauses[:2] in ([30, 30], [31, 31], [30, 31], [31, 30]) and len(pauses) == 2
    assert services.pf.global_inits == 2 and services.pf.recovery  # the retries start from global particles
    retries = [r for r in bb.get(keys.RECOVERIES) if r[1] == "retry_later"]
    assert len(retries) == 2 and "attempt 1 of 3" in retries[0][2] and "not converged within 10 s" in retries[0][2]
    msg = loc.feedback_message
    assert "3 spins of up to 10 s, 3 s apart" in msg and "whole free space" in msg and "36 s in all" in msg
    assert robot.cmd == (0.0, 0.0) and bb.get(keys.LOCALIZED) is False


def test_a_retry_can_converge():
    bb = fresh_blackboard()
    robot = FakeRobot()
    loc = Localize(params=LocalizeParams(omega=1.0, budget=10.0, settle=0.3, attempts=3, retry_delay=3.0))
    loc.setup(robot=robot)  # no services: no global escalation, still retried
    for _ in range(400):
        bb.set(keys.POSE, robot.pose)
        bb.set(keys.POSE_SPREAD, SPREAD if robot.t < 14.0 else (0.02, math.radians(1), 1.0))
        loc.tick_once()
        if loc.status != S.RUNNING:
            break
        robot.step(0.1)
    assert loc.status == S.SUCCESS and bb.get(keys.LOCALIZED) is True
    assert 13.0 + 2 * math.pi <= robot.t <= 13.0 + 2 * math.pi + 1.5  # the second attempt's full turn


def test_the_localize_job_holds_the_tree_while_retrying_and_gives_up_with_what_was_tried():
    from mission.tree import localize_job

    bb = fresh_blackboard()
    robot = FakeRobot()
    lower = []

    class Lower(py_trees.behaviour.Behaviour):  # a lower-priority job: must not run while not localized
        def update(self):
            lower.append(robot.t)
            return S.RUNNING

    job = localize_job(LocalizeParams(omega=1.0, budget=5.0, settle=0.3, attempts=2, retry_delay=2.0))
    root = py_trees.composites.Selector("Priorities", memory=False, children=[job, Lower("Wander")])
    for node in root.iterate():
        node.setup(robot=robot, services=Services())
    for _ in range(200):
        bb.set(keys.POSE, robot.pose)
        bb.set(keys.POSE_SPREAD, SPREAD)
        root.tick_once()
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    assert not lower
    status, reason = bb.get(keys.OUTCOME)
    assert status == "failure" and reason.startswith("could not localize (not converged within 5 s")
    assert "tried 2 spins of up to 5 s, 2 s apart" in reason
