"""The whole mission tree with what needs the robot's body substituted by mocks (BehaviorTree.CPP
style, ``mission.substitute``): every approach arrives after 2 s of simulated time, the arm's pick
and toss succeed (or fail, as a test scripts them), the hook watch never feels a ring fall, and
people hear the robot wherever it stands. What remains is the story's logic: the order of the
jobs, the guards, the questions and answers, the bookkeeping of attempts and recoveries. It runs
tick for tick, deterministic, in a fraction of a second; the tests assert statuses and the
blackboard, never time.
"""

from __future__ import annotations

import copy
import re
import time

import py_trees

from behaviours import keys
from behaviours.recovery import counts
from mission.testing import FakeRobot, FakeTracker, Kit, Person, anywhere, letters
from test_story_tree import GALLERY, world_objects

S = py_trees.common.Status

RULES = {
    "mocks": {"arrive": {"status": "SUCCESS", "delay": 2.0}},
    "rules": {
        "type:Approach": "arrive",                                 # every drive to a goal
        "type:Reposition": "arrive",                               # and to where she hears
        "type:PickRing": {"status": "SUCCESS", "delay": 3.0},     # the arm: its results scripted
        "type:TossCoin": {"status": "SUCCESS", "delay": 3.0},
        "type:HookWatch": "AlwaysFailure",                         # no hook load to watch: no ring falls
    },
}
GARGAMEL = {"long or short": "The longer the better.", "dark or bright": "Raven hair, like the night.",
            "like her": "Yes, she is lovely."}
ANNA = {"favourite colour": "Emerald, like the forest.", "marry": "Yes!"}


def story(rules=RULES, *, max_ticks=5000, watch=()):
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY, people=[
        Person("gargamel", (1.5, 3.9), (0, -1), GARGAMEL, hears=anywhere),
        Person("anna", (4.5, 3.9), (0, -1), ANNA, hears=anywhere)])
    kit = Kit(robot, tracker=FakeTracker(world_objects()))
    tree = kit.tree(rules=rules)
    ticks = kit.tick_until(tree, lambda root: kit.bb.get(keys.OUTCOME) is not None, max_ticks=max_ticks, watch=watch)
    kit.close()
    return kit, tree, ticks


def test_the_whole_story_to_she_said_yes_with_the_approaches_mocked(measured):
    wall0 = time.perf_counter()
    kit, tree, ticks = story(watch=["Go to Gargamel", "Go to her with the ring"])
    wall = time.perf_counter() - wall0
    print(f"the whole story: {ticks.ticks} ticks, {kit.robot.t:.1f} s simulated, {wall:.2f} s wall")
    measured(f"{ticks.ticks} ticks to 'anna said yes' ({kit.robot.t:.1f} s simulated, {wall:.2f} s wall)")
    assert kit.bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert not any(type(n).__name__ in ("Approach", "PickRing", "TossCoin", "HookWatch") for n in tree.root.iterate())
    # the mocked approach to Gargamel: RUNNING 2 s (20 ticks), then SUCCESS, once
    assert "R" * 20 + "S" in letters(ticks.of("Go to Gargamel"))
    # to her with the ring once, at the end: never ticked (-), 2 s RUNNING, then done (SUCCESS kept)
    assert re.fullmatch(r"-+R{20}S+", letters(ticks.of("Go to her with the ring")))
    # the story's logic, untouched: his taste, her colour, his approval, coin, ring, the proposal
    said = " ".join(kit.robot.said)
    assert said.index("long or short") < said.index("favourite colour") < said.index("like her") < said.index("marry")
    writes = kit.writes
    writes.assert_wrote("Pick the nearest match", keys.WOMAN, "anna")
    writes.assert_wrote("Coin done", keys.COIN, "green")
    writes.assert_wrote("Ring done", keys.RING, "green")
    writes.assert_only_writers(keys.RING, {"Ring done"})
    assert counts(kit.bb.get(keys.RECOVERIES)) == {}  # nothing failed: no recovery fired
    assert all(v == 0.0 for v, _ in kit.robot.cmds)  # the base only turned (localizing, looking): mocks arrive


def test_the_mocked_story_is_the_same_tick_for_tick():
    _, _, a = story(watch=["Talk to Gargamel", "Toss the coin"])
    _, _, b = story(watch=["Talk to Gargamel", "Toss the coin"])
    assert a.letters == b.letters and a.watched == b.watched and a.times == b.times


def _pick(statuses):
    rules = copy.deepcopy(RULES)
    rules["rules"]["type:PickRing"] = {"statuses": statuses, "delay": 3.0}
    return story(rules, max_ticks=20000, watch=["Ring/Pick the ring"])


def test_a_pick_that_fails_twice_is_retried_later_and_the_story_goes_on():
    kit, _, ticks = _pick(["FAILURE", "FAILURE", "SUCCESS"])
    assert kit.bb.get(keys.OUTCOME) == ("success", "anna said yes")
    picks = letters(ticks.of("Ring/Pick the ring")).replace("-", "")
    assert picks.count("F") == 2 and picks.count("S") == 1 and picks.rstrip("R").endswith("S")
    recoveries = kit.bb.get(keys.RECOVERIES)
    assert counts(recoveries) == {"retry_later": 2}  # two retries, spaced: no set-aside within a round
    assert [trigger.rsplit("; ", 1)[1] for _, _, trigger in recoveries] == ["next try in 3 s", "next try in 6 s"]
    kit.writes.assert_wrote("Ring done", keys.RING, "green")


def test_a_pick_that_fails_a_whole_round_is_set_aside_then_taken_up_again():
    kit, _, ticks = _pick(["FAILURE"] * 3 + ["SUCCESS"])
    assert kit.bb.get(keys.OUTCOME) == ("success", "anna said yes")
    kinds = [kind for _, kind, _ in kit.bb.get(keys.RECOVERIES)]
    # three failures: set aside, looked at again, taken up again (something new is known), picked
    assert kinds == ["retry_later", "retry_later", "set_aside", "re_look", "reconsider"]
    assert letters(ticks.of("Ring/Pick the ring")).replace("-", "").count("F") == 3
    kit.writes.assert_wrote("Ring done", keys.RING, "green")


def test_a_pick_that_never_works_gives_her_up_with_what_was_tried():
    kit, _, _ = _pick(["FAILURE"])
    assert kit.bb.get(keys.OUTCOME)[0] == "failure"
    assert kit.bb.get(keys.REJECTED)["anna"] == "could not pick the green ring (tried 9 times in 3 rounds: mock x9)"
    round_ = ["retry_later", "retry_later", "set_aside", "re_look", "reconsider"]
    kinds = [kind for _, kind, _ in kit.bb.get(keys.RECOVERIES)]
    assert kinds[:12] == round_ + round_ + ["retry_later", "retry_later"]  # then the third round's last try


def test_a_job_whose_guard_comes_true_preempts_the_wander_at_once():
    # the wander's drives never arrive (RUNNING); Gargamel's face is confirmed at 20 s: at that very
    # tick the wander's drive is stopped (INVALID) and the drive to Gargamel starts
    rules = copy.deepcopy(RULES)
    rules["rules"] = {"Go to point": {"status": "RUNNING"}, **rules["rules"]}
    gargamel_face = world_objects()[0]
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY,
                      people=[Person("gargamel", (1.5, 3.9), (0, -1), GARGAMEL, hears=anywhere)])
    kit = Kit(robot, tracker=FakeTracker(later=[(20.0, gargamel_face)]))
    tree = kit.tree(rules=rules)
    ticks = kit.tick_until(tree, lambda root: None not in (kit.bb.get(keys.PREFS) or (None,)), max_ticks=2000,
                           watch=["Go to point", "Go to Gargamel"])
    wander, to_him = letters(ticks.of("Go to point")), letters(ticks.of("Go to Gargamel"))
    start = to_him.index("R")
    assert ticks.times[start] == 20.0  # the tick the face is confirmed
    assert wander[start - 1] == "R" and wander[start] == "-"  # the wander was driving; stopped that tick
    assert kit.bb.get(keys.PREFS) == ("long", "dark")
