"""The story judged from ground truth alone (mission.report.score_story and judge): what the
people actually said (the simulator's record, with speakers), the picture shown to Gargamel, the
ring on the hook as she said yes, the coin in her well and the simulator's clock; never the
robot's belief.

Each case plays the story's steps in a real Simulation of the box world, the robot put in front of
each face by the simulator (as ``mission perceive`` does) instead of driving there, with the real
arm, speech and people."""

from __future__ import annotations

import math

import numpy as np
import pytest

import simworlds

from mission import report as scoring
from mission.fault_matrix import reason_head
from sim.simulator import Simulation
from simworlds import box_world, box_world_doc

#: What the robot believes at the end of a mission it thinks it won.
BELIEF = {"gargamel_found": True, "woman": "anna", "favourite_colour": "green", "approved": True,
          "final_answer": "Yes, I will marry him."}
ROBOT_SUCCESS = ("success", "anna said yes")


def face_front(sim, name, dist=0.6):
    f = next(f for f in sim.truth.faces() if f["name"] == name)
    (fx, fy, _), (nx, ny) = f["position"], f["normal"]
    x, y = fx + nx * dist, fy + ny * dist
    sim.place_robot((x, y, math.atan2(fy - y, fx - x)))


def ask(sim, text, wait=8.0):
    return simworlds.ask(sim, text, wait)


def toss_coin(sim):
    """Right side to the well, tine over it, release (as tests/sim/test_arm.py)."""
    r, a = sim.robot, sim.config.robot.arm
    wx, wy, _ = sim.truth.wells()[0]["position"]
    sim.place_robot((wx, wy + a.tip_reach + 0.20, 0.0))
    r.arm.command(lift=0.52)
    sim.step(1.5)
    r.arm.command(extend=0.20)
    sim.step(2.0)
    assert r.arm.release_coin()
    sim.step(2.0)
    r.arm.command(extend=0.0)
    sim.step(1.0)


def pick_ring(sim):
    """Right side to the ring's wall, tine through the hole, lift, retract (as tests/sim/test_arm.py)."""
    r, a = sim.robot, sim.config.robot.arm
    rx, ry, rz = sim.truth.rings()[0]["position"]
    nx, ny = sim.truth.rings()[0]["normal"]
    d = a.tip_reach + 0.20 - 0.04
    sim.place_robot((rx + nx * d, ry + ny * d, math.atan2(ny, nx) - math.pi / 2))
    r.arm.command(lift=rz - 0.02, extend=0.0)
    sim.step(1.0)
    r.arm.command(extend=0.20)
    sim.step(2.0)
    r.arm.command(lift=rz + 0.08)
    sim.step(1.0)
    r.arm.command(extend=0.0)
    sim.step(2.0)


def play(sim, *, show_to="gargamel", ask_approval=True, wait_before_proposal=0.0):
    """The story's steps; returns what the robot heard to its proposal."""
    face_front(sim, "gargamel")
    assert ask(sim, "Hello! What do you like in a woman?")
    face_front(sim, show_to)
    sim.robot.show(np.full((25, 25), 128, dtype=np.uint8))
    if ask_approval:
        face_front(sim, "gargamel")
        assert ask(sim, "This is anna. Do you like her?")
    toss_coin(sim)
    pick_ring(sim)
    assert sim.truth.held_ring_colour() == "green"
    sim.step(wait_before_proposal)
    face_front(sim, "anna")
    return ask(sim, "Will you marry Gargamel?")


def judged(world, **kw):
    with Simulation(world, seed=0, noise="none") as sim:
        heard = play(sim, **kw)
        story = scoring.score_story(sim, BELIEF)
        return heard, story, scoring.judge(ROBOT_SUCCESS, story), sim.truth.said


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("story"))


def test_the_story_played_through_is_judged_success(world):
    heard, story, (success, reason), said = judged(world)
    assert heard and story["judged_success"] and story["judged_reasons"] == []
    assert success is True and reason == "anna said yes"
    assert story["said_yes_truth"] and story["ring_held_colour"] == "green" and story["coin_in_well"]
    assert story["approved_by_gargamel_truth"] and story["within_budget_truth"]
    assert story["picture_shown_to_gargamel_at_s"] < story["approval_at_s"] < story["said_yes_at_s"]
    yes = [u for u in said if u.speaker == "anna"][-1]
    assert yes.meaning == (("marry", True),) and yes.ring == "green" and yes.text == heard


def test_robot_believes_success_but_she_said_no(tmp_path):
    doc = box_world_doc()
    doc["people"][1]["will_marry"] = False
    from simworlds import write_world
    from sim.world_file import load_world

    heard, story, (success, reason), _ = judged(load_world(write_world(tmp_path, doc)))
    assert heard  # she answered, and the robot would have to have misunderstood her
    assert not story["judged_success"] and not story["said_yes_truth"]
    assert success is False
    assert reason == "the robot believed it succeeded, but the ground truth disagrees (anna said no; anna is not willing)"
    assert reason_head(reason) == "the robot believed it succeeded, but the ground truth disagrees"
    assert "anna said no" in reason and "anna is not willing" in reason


def test_approval_counts_only_after_her_picture_was_shown_to_him(world):
    # the picture shown to anna, not to him; he is asked within the minute and says yes (the
    # simulated Gargamel only checks that some picture was shown lately)
    heard, story, (success, reason), said = judged(world, show_to="anna")
    garg = [u for u in said if u.speaker == "gargamel" and u.about == "anna"]
    assert garg and garg[-1].meaning == (("approve", True),) and garg[-1].shown_at is None
    assert heard and story["said_yes_truth"] and not story["approved_by_gargamel_truth"]
    assert success is False and "Gargamel approved anna without a picture shown to him" in reason


def test_gargamel_never_asked_is_failure(world):
    _, story, (success, reason), _ = judged(world, ask_approval=False)
    assert success is False and "Gargamel never answered whether he likes anna" in reason


def test_the_time_budget_is_the_simulators_clock(tmp_path):
    from simworlds import write_world
    from sim.world_file import load_world

    world = load_world(write_world(tmp_path, box_world_doc(time_budget=30)))
    heard, story, (success, reason), _ = judged(world, wait_before_proposal=20.0)
    assert heard and story["said_yes_truth"] and story["said_yes_at_s"] > 30
    assert not story["within_budget_truth"] and success is False
    assert "past the 30 s budget" in reason


def test_the_robots_own_failure_is_kept():
    story = {"judged_success": True, "judged_reasons": []}
    assert scoring.judge(("failure", "time budget exceeded"), story) == (False, "time budget exceeded")
