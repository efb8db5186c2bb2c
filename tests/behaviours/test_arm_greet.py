"""Arm and speech behaviours in isolation against a fake robot: tick by tick, budgets, outcomes
checked from the arm's own sensing, answers understood by tokens, re-asking, preemption."""

from __future__ import annotations

import math

import py_trees

from behaviours import keys
from behaviours.arm import ArmParams, PickRing, TossCoin
from behaviours.greet import Ask
from behaviours.language import parse_colour, parse_yes_no
from mission.testing import FakeRobot, Person, fresh_blackboard

S = py_trees.common.Status


def run(bb, b, robot, n):
    out = []
    for _ in range(n):
        bb.set(keys.POSE, robot.pose)
        b.tick_once()
        out.append(b.status)
        if b.status != S.RUNNING:
            break
        robot.step(0.1)
    return out


def test_toss_coin_moves_over_the_well_and_releases_one_coin():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 2.0, 0.0))  # the well 0.36 m to the right (-y)
    b = TossCoin("toss", lambda bb: (2.0, 1.64))
    b.setup(robot=robot)
    st = run(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS
    assert robot.arm.coins == 2 and len(robot.arm.released) == 1
    # the coin was released with the tine over the well: extension = 0.36 - 0.14
    assert (None, 0.22) in [(l, round(e, 2) if e is not None else None) for l, e in robot.arm.commands]
    assert robot.arm.pos["arm_extend"] == 0.0  # retracted afterwards


def test_toss_coin_refuses_with_a_ring_on_the_hook():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 2.0, 0.0))
    robot.arm.load = 0.49  # a ring hangs at the tine's tip, where the coin leaves
    b = TossCoin("toss", lambda bb: (2.0, 1.64))
    b.setup(robot=robot)
    assert run(bb, b, robot, 5) == [S.FAILURE] and "ring is on the hook" in b.feedback_message
    assert robot.arm.coins == 3 and not robot.arm.released


def test_toss_coin_fails_out_of_reach_and_when_the_arm_is_stuck():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 2.0, 0.0))
    b = TossCoin("toss", lambda bb: (2.0, 1.0))  # 1 m away: beyond the arm
    b.setup(robot=robot)
    assert run(bb, b, robot, 5) == [S.FAILURE] and "out of reach" in b.feedback_message
    robot.arm.stuck = True
    b = TossCoin("toss", lambda bb: (2.0, 1.64), params=ArmParams(step_budget=2.0))
    b.setup(robot=robot)
    st = run(bb, b, robot, 100)
    assert st[-1] == S.FAILURE and len(st) in (21, 22) and "did not reach" in b.feedback_message
    assert robot.arm.coins == 3


def test_pick_ring_checks_the_hook_load():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 0.52, 0.0))
    ring = (2.0, 0.18, 0.4)
    b = PickRing("pick", lambda bb: ring)
    b.setup(robot=robot)
    st = run(bb, b, robot, 200)
    assert st[-1] == S.FAILURE and "no ring on the hook" in b.feedback_message  # nothing hangs there
    robot.arm.load = 0.49  # a ring's weight on the hook
    b.setup(robot=robot)
    before = len(robot.arm.commands)
    st = run(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS
    lifts = [round(l, 3) for l, e in robot.arm.commands[before:] if l is not None]
    exts = [round(e, 3) for l, e in robot.arm.commands[before:] if e is not None]
    p = ArmParams()
    # in below the ring's centre, then up past where the tine meets the hole's top
    assert lifts == [round(0.4 - p.ring_below, 3), round(0.4 - p.ring_below + p.ring_lift, 3)]
    assert 0.4 - p.ring_below + p.ring_lift > 0.4 + 0.055 - 0.01 + 0.015  # 1.5 cm of push at least
    assert exts == [0.0, 0.24, 0.0]  # out 4 cm past the ring's plane (0.34 + 0.04 - 0.14), back in


def person(answers):
    return Person("anna", (2.0, 3.9), (0.0, -1.0), answers)


def ask(robot, parse, **kw):
    got = {}
    b = Ask("ask", "What is your favourite colour?", parse, lambda bb, v, t: got.update(v=v, t=t), **kw)
    b.setup(robot=robot)
    return b, got


def test_ask_understands_tokens_not_substrings():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 3.3, math.pi / 2), people=[person({"favourite colour": "I know it's sudden, but yes."})])
    b, got = ask(robot, parse_yes_no)
    st = run(bb, b, robot, 50)
    assert st[-1] == S.SUCCESS and got["v"] is True  # "know" did not count as "no"


def test_ask_again_twice_then_give_up_with_a_reason():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 3.3, math.pi / 2), people=[person({"favourite colour": "Pardon?"})])
    b, got = ask(robot, parse_colour, retries=2)
    st = run(bb, b, robot, 200)
    assert st[-1] == S.FAILURE
    assert b.feedback_message == "no answer after 3 asks (unclear 'Pardon?', unclear 'Pardon?', unclear 'Pardon?')"
    assert len(robot.said) == 3 and robot.said[1].startswith("Sorry")  # asked, then twice again
    assert [k for _, k, _ in bb.get(keys.RECOVERIES)] == ["re_ask", "re_ask"]
    assert not got


def test_no_answer_fails_after_the_listen_budget():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 1.0, 0.0), people=[person({"favourite colour": "Red."})])  # too far to hear
    b, got = ask(robot, parse_colour, listen_budget=5.0, retries=0, speech_rate=None)
    st = run(bb, b, robot, 200)
    assert st[-1] == S.FAILURE and b.feedback_message == "no answer after 1 ask (silence)" and len(st) in (51, 52)
    assert bb.get(keys.RECOVERIES) == ()


def test_ask_preempted_terminates_once():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(2.0, 3.3, math.pi / 2), people=[person({"favourite colour": "Red."})])
    b, got = ask(robot, parse_colour)
    calls = []
    orig = b.terminate
    b.terminate = lambda s: (calls.append(s), orig(s))
    run(bb, b, robot, 3)
    b.stop(S.INVALID)
    assert calls == [S.INVALID]


def test_a_behaviour_ticked_before_setup_says_so_in_one_sentence():
    import pytest

    from behaviours.greet import Say

    b = Say("Greet", "hello")
    with pytest.raises(RuntimeError, match="'Greet' is not set up: call setup\\(robot=..."):
        b.tick_once()
    with pytest.raises(ValueError, match="setup\\(\\) needs robot="):
        b.setup()
