"""Asking again: unclear answers and silence make Ask ask again, rephrased, a bounded number of
times; every re-ask is a recorded ``re_ask`` recovery with its trigger; then FAILURE naming what
was tried. Ticked against the fake robot, whose person answers from a script."""

from __future__ import annotations

import math

import py_trees
import pytest

from behaviours import keys
from behaviours.greet import REASK_PREFIXES, Ask
from behaviours.language import parse_colour, parse_yes_no
from behaviours.recovery import counts
from mission.testing import FakeRobot, Person, drive, fresh_blackboard

S = py_trees.common.Status
QUESTION = "What is your favourite colour?"


class ScriptedRobot(FakeRobot):
    """The person in front answers the k-th question with the k-th reply of ``script`` (None:
    says nothing), after ``delay`` s."""

    def __init__(self, script, *, delay=1.0, **kw):
        super().__init__(pose=(2.0, 3.3, math.pi / 2), people=[Person("anna", (2.0, 3.9), (0.0, -1.0))], **kw)
        self.script = list(script)
        self.delay = delay

    def say(self, text):
        from robot_api.messages import Utterance

        self.said.append(text)
        if self._listener() is not None and self.script:
            reply = self.script.pop(0)
            if reply is not None:
                self._heard.append(Utterance(self.t + self.delay, reply))


def ask(robot, parse=parse_colour, **kw):
    got = {}
    b = Ask("ask", QUESTION, parse, lambda bb, v, t: got.update(v=v, t=t), **kw)
    b.setup(robot=robot)
    return b, got


def kinds_and_triggers(bb):
    return [(kind, trigger) for _, kind, trigger in bb.get(keys.RECOVERIES)]


def test_understood_at_once_records_no_recovery():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Blue, like the sea."])
    b, got = ask(robot)
    st = drive(bb, b, robot, 100)
    assert st[-1] == S.SUCCESS and got["v"] == "blue"
    assert robot.said == [QUESTION] and bb.get(keys.RECOVERIES) == ()


def test_a_hedge_is_asked_again_then_understood():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Hmm, I'm not sure.", "Red, definitely red."])
    b, got = ask(robot)
    st = drive(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS and got == {"v": "red", "t": "Red, definitely red."}
    assert kinds_and_triggers(bb) == [("re_ask", "unclear: \"Hmm, I'm not sure.\"")]
    assert robot.said == [QUESTION, REASK_PREFIXES["unclear"][0] + QUESTION]
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 1}


def test_silence_is_asked_again_within_the_listen_budget():
    bb = fresh_blackboard()
    robot = ScriptedRobot([None, "Green."])
    b, got = ask(robot, listen_budget=4.0, speech_rate=None)
    st = drive(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS and got["v"] == "green"
    assert kinds_and_triggers(bb) == [("re_ask", "silence")]
    (t_re_ask, _, _), = bb.get(keys.RECOVERIES)
    assert 4.0 < t_re_ask <= 4.2  # the budget is simulated time, counted from the question
    assert robot.said[1] == REASK_PREFIXES["silence"][0] + QUESTION


def test_three_asks_then_failure_naming_what_was_tried():
    bb = fresh_blackboard()
    robot = ScriptedRobot([None, "hmm", "Either red or blue."])
    b, got = ask(robot, listen_budget=3.0, speech_rate=None)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.FAILURE and not got
    assert b.feedback_message == "no answer after 3 asks (silence, unclear 'hmm', unclear 'Either red or blue.')"
    assert kinds_and_triggers(bb) == [("re_ask", "silence"), ("re_ask", "unclear: 'hmm'")]  # two re-asks, not three
    assert len(robot.said) == 3 and len(set(robot.said)) == 3  # each ask worded differently


def test_silence_throughout_fails_after_every_budget_is_spent():
    bb = fresh_blackboard()
    robot = ScriptedRobot([])
    b, got = ask(robot, listen_budget=2.0, retries=2, speech_rate=None)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.FAILURE and b.feedback_message == "no answer after 3 asks (silence, silence, silence)"
    assert 60 <= len(st) <= 64  # 3 x 2 s of simulated time at 10 Hz, never longer
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 2}


def test_the_wait_counts_from_the_end_of_the_robots_own_sentence():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Yellow."], delay=4.0)  # answers 4 s after the question starts
    b, got = ask(robot, listen_budget=2.0, speech_rate=10.0)  # 30 characters: said in 3 s, then 2 s to answer
    st = drive(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS and got["v"] == "yellow" and bb.get(keys.RECOVERIES) == ()


def test_callers_rephrasings_are_used_in_turn():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Pardon?", "What?", "Hmm."])
    reph = ("Which colour do you like best?", lambda bb: "Your favourite colour, please?")
    b, got = ask(robot, rephrasings=reph)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.FAILURE
    assert robot.said == [QUESTION, "Which colour do you like best?", "Your favourite colour, please?"]
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 2}


def test_a_hedge_is_never_taken_for_a_no():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["I don't know.", "No idea, let me think.", "Why not!"])
    b, got = ask(robot, parse_yes_no)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.SUCCESS and got["v"] is True
    assert [t for _, t in kinds_and_triggers(bb)] == ["unclear: \"I don't know.\"", "unclear: 'No idea, let me think.'"]


def test_ask_starts_afresh_after_a_failure():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["hmm"] * 3 + ["Black."])
    b, got = ask(robot)
    assert drive(bb, b, robot, 500)[-1] == S.FAILURE
    assert drive(bb, b, robot, 500)[-1] == S.SUCCESS and got["v"] == "black"
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 2}  # the second ask understood at once


@pytest.mark.parametrize("kw", [dict(retries=-1), dict(listen_budget=0.0), dict(speech_rate=0.0)])
def test_bad_options_raise_at_the_boundary(kw):
    with pytest.raises(ValueError):
        Ask("ask", QUESTION, parse_colour, lambda *a: None, **kw)


# ------------------------------------------------------------------ hearing an answer twice (check)

CHECK = "Did I hear you right: your favourite colour is {}?"


def check_colour(bb, value):
    return CHECK.format(value)


def check_marry(bb, value):
    return "Just to be sure: will you marry Gargamel?"


def test_a_checked_answer_needs_a_second_reply_that_agrees():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Blue.", "Azure, like the sky."])
    b, got = ask(robot, check=check_colour)
    st = drive(bb, b, robot, 200)
    assert st[-1] == S.SUCCESS and got["v"] == "blue"
    assert robot.said == [QUESTION, CHECK.format("blue")]
    assert bb.get(keys.RECOVERIES) == ()  # the check is part of the question, not a recovery


def test_a_plain_yes_to_the_check_agrees_and_a_no_withdraws_the_value():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Red.", "Exactly."])
    b, got = ask(robot, check=check_colour)
    assert drive(bb, b, robot, 200)[-1] == S.SUCCESS and got["v"] == "red"

    bb = fresh_blackboard()
    robot = ScriptedRobot(["Red.", "No.", "Green.", "Yes, that's right."])
    b, got = ask(robot, check=check_colour)
    assert drive(bb, b, robot, 300)[-1] == S.SUCCESS and got["v"] == "green"
    assert kinds_and_triggers(bb) == [("re_ask", "denied: 'red'")]
    assert robot.said == [QUESTION, CHECK.format("red"), REASK_PREFIXES["disagree"][0] + QUESTION,
                          CHECK.format("green")]


def test_a_misheard_refusal_is_caught_by_the_check():
    """"Certainly not." heard as "Certainly": the check hears a no, the question asked again
    settles it (the first value heard twice wins)."""
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Certainly", "Certainly not.", "No, I don't know him well enough."])
    b, got = ask(robot, parse_yes_no, check=check_marry)
    st = drive(bb, b, robot, 300)
    assert st[-1] == S.SUCCESS and got["v"] is False
    assert kinds_and_triggers(bb) == [("re_ask", "disagree: True then False")]
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 1}
    assert len(robot.said) == 3


def test_a_yes_to_the_check_of_a_yes_no_answer_is_the_answer_again_not_agreement():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["it not!", "Yes!", "Why not!"])  # "Why not!" misheard as "it not!"
    b, got = ask(robot, parse_yes_no, check=check_marry)
    st = drive(bb, b, robot, 300)
    assert st[-1] == S.SUCCESS and got["v"] is True
    assert kinds_and_triggers(bb) == [("re_ask", "disagree: False then True")]


def test_answers_that_never_agree_fail_naming_them():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Red.", "Blue.", "Green.", "Yellow."])
    b, got = ask(robot, check=check_colour, retries=2)
    st = drive(bb, b, robot, 400)
    assert st[-1] == S.FAILURE and not got
    assert b.feedback_message == ("no answer after 4 asks (disagree 'red' then 'blue', "
                                  "disagree 'blue' then 'green', disagree 'green' then 'yellow')")
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 2}


def test_a_silent_check_is_asked_again_and_the_first_reply_still_counts():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Black.", None, "Black, always black."])
    b, got = ask(robot, check=check_colour, listen_budget=3.0, speech_rate=None)
    st = drive(bb, b, robot, 300)
    assert st[-1] == S.SUCCESS and got["v"] == "black"
    assert kinds_and_triggers(bb) == [("re_ask", "silence")]


def test_one_clear_answer_then_only_silence_is_taken_when_the_re_asks_are_spent():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Blue.", None, None, None, None])
    b, got = ask(robot, check=check_colour, listen_budget=2.0, speech_rate=None, retries=3)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.SUCCESS and got == {"v": "blue", "t": "Blue."}
    assert b.feedback_message.startswith("understood 'blue' (heard once, unchecked: silence")
    assert counts(bb.get(keys.RECOVERIES)) == {"re_ask": 3}


def test_a_contested_answer_is_never_taken_unchecked():
    bb = fresh_blackboard()
    robot = ScriptedRobot(["Blue.", "Red.", None, None, None])
    b, got = ask(robot, check=check_colour, listen_budget=2.0, speech_rate=None, retries=3)
    st = drive(bb, b, robot, 500)
    assert st[-1] == S.FAILURE and not got
    assert b.feedback_message.startswith("no answer after ")
