"""Converse: on silence the robot moves to where the person hears it, then asks again; ticked
against the fake robot (a person who hears only near her face), the status asserted on the way."""

from __future__ import annotations

import math

import py_trees
import pytest

from behaviours import keys
from behaviours.converse import Converse, Place
from behaviours.greet import Ask, HeardAt
from behaviours.language import parse_colour
from behaviours.recovery import counts
from mission.testing import FakeRobot, Person, drive, fresh_blackboard, services_for

S = py_trees.common.Status
FACE = (2.0, 3.9)
CLOSE = (2.0, 3.45, math.pi / 2)  # 0.45 m in front of her face, facing it


def _near(pose, dist=0.56):
    return math.hypot(pose[0] - FACE[0], pose[1] - FACE[1]) <= dist


def _conversation(start, *, repositions=2, places=(Place(CLOSE, "in front of anna's face, 0.45 m"),)):
    bb = fresh_blackboard()
    robot = FakeRobot(pose=start, people=[Person("anna", FACE, (0.0, -1.0), {"favourite colour": "Blue."},
                                                 hears=_near)])
    got = {}
    ask = Ask("Ask her colour", "What is your favourite colour?", parse_colour, lambda bb, v, t: got.update(v=v),
              who=lambda bb: "anna")
    node = Converse(ask, places=lambda bb, services: list(places), repositions=repositions)
    services = services_for(robot)
    for n in node.iterate():
        n.setup(robot=robot, services=services)
    return bb, robot, node, got


def test_silence_moves_the_robot_then_it_asks_again_and_is_heard():
    bb, robot, node, got = _conversation((2.0, 3.0, math.pi / 2))  # 0.9 m out: she does not hear
    asked_from = []
    st = drive(bb, node, robot, 600, on_tick=lambda i: asked_from.append(robot.pose) if len(robot.said) >
               len(asked_from) else None)
    assert st[-1] == S.SUCCESS and S.FAILURE not in st and got["v"] == "blue"
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 1, "reposition": 1}
    (_, _, trigger), = [r for r in bb.get(keys.RECOVERIES) if r[1] == "reposition"]
    assert trigger == "anna silent at (2.00, 3.00): to in front of anna's face, 0.45 m (2.00, 3.45) for Ask her colour"
    # the first ask from where it stood, the next from the new place, within 6 cm of it
    assert robot.said[0] == "What is your favourite colour?" and robot.said[1].startswith("Sorry, I did not hear you.")
    assert math.hypot(asked_from[1][0] - CLOSE[0], asked_from[1][1] - CLOSE[1]) < 0.06
    (h,) = bb.get(keys.HEARD_FROM)["anna"]
    assert isinstance(h, HeardAt) and math.hypot(h.pose[0] - CLOSE[0], h.pose[1] - CLOSE[1]) < 0.06


def test_without_moves_left_silence_is_asked_again_in_place_and_ends_in_failure():
    bb, robot, node, got = _conversation((2.0, 3.0, math.pi / 2), repositions=0)
    st = drive(bb, node, robot, 1000)
    assert st[-1] == S.FAILURE and "v" not in got
    assert node.feedback_message.startswith("no answer after 3 asks (silence, silence, silence)")
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 2}
    assert robot.pose == (2.0, 3.0, math.pi / 2) and not bb.get(keys.HEARD_FROM)


def test_no_place_left_to_go_asks_in_place():
    # the only place offered is where it stands: nothing to move to
    bb, robot, node, got = _conversation((2.0, 3.0, math.pi / 2), places=(Place((2.0, 3.0, math.pi / 2), "here"),))
    st = drive(bb, node, robot, 1000)
    assert st[-1] == S.FAILURE and "reposition" not in counts(bb.get(keys.RECOVERIES))


def test_a_conversation_needs_to_know_whom_it_talks_to():
    with pytest.raises(ValueError, match="who="):
        Converse(Ask("a", "q?", parse_colour, lambda *a: None), places=lambda bb, s: [])
