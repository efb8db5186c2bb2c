"""Speech: people answer only within 1 m in front of their face, in varied sentences, true to the
world file."""

from __future__ import annotations

import math

import numpy as np
import pytest

import simworlds

from sim import people
from sim._bullet import pb
from sim.simulator import Simulation
from simworlds import box_world, box_world_doc, write_world
from sim.world_file import load_world


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)


def face_front(sim, name, dist=0.6, lateral=0.0, turn=0.0):
    f = next(f for f in sim.truth.faces() if f["name"] == name)
    (fx, fy, _), (nx, ny) = f["position"], f["normal"]
    x, y = fx + nx * dist - ny * lateral, fy + ny * dist + nx * lateral
    place(sim, x, y, math.atan2(fy - y, fx - x) + turn)


def ask(sim, text, wait=8.0):
    return simworlds.ask(sim, text, wait)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("speech"))


def test_answers_only_within_one_metre_and_in_front(world):
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "anna", dist=0.6)
        assert ask(sim, "What is your favourite colour?") in people.COLOUR_PHRASES["green"]
        face_front(sim, "anna", dist=1.3)  # too far
        assert ask(sim, "What is your favourite colour?") is None
        face_front(sim, "anna", dist=0.6, lateral=0.8)  # beside the face, not in front
        assert ask(sim, "What is your favourite colour?") is None
        face_front(sim, "anna", dist=0.6, turn=math.radians(90))  # in front but looking away
        assert ask(sim, "What is your favourite colour?") is None
        face_front(sim, "anna", dist=0.9, lateral=0.2)
        assert ask(sim, "What is your favourite colour?") in people.COLOUR_PHRASES["green"]


def test_answers_are_varied_and_true_to_the_world(tmp_path):
    doc = box_world_doc()
    doc["people"][0]["prefers"] = {"hair_length": "short", "hair_colour": "bright"}
    doc["people"][1]["favourite_colour"] = "blue"
    doc["people"][1]["will_marry"] = False
    world = load_world(write_world(tmp_path, doc))
    colour, length, hair, proposal = set(), set(), set(), set()
    for seed in range(12):
        with Simulation(world, seed=seed, noise="none") as sim:
            face_front(sim, "anna")
            colour.add(ask(sim, "Hello! What is your favourite colour?"))
            proposal.add(ask(sim, "Will you marry Gargamel?"))
            face_front(sim, "gargamel")
            length.add(ask(sim, "Gargamel, do you like long or short hair?"))
            hair.add(ask(sim, "And do you like dark or bright hair colour?"))
    assert colour <= set(people.COLOUR_PHRASES["blue"]) and len(colour) >= 3
    assert any("blue" not in c.lower() for c in colour)  # not always the bare keyword
    assert length <= set(people.LENGTH_PHRASES["short"]) and len(length) >= 3
    assert any("short" not in c.lower() for c in length)
    assert hair <= set(people.HAIR_COLOUR_PHRASES["bright"]) and len(hair) >= 3
    assert proposal <= set(people.NO_RING) and len(proposal) >= 2  # no ring held: no answer yet


def test_gargamel_answers_both_when_asked_what_he_likes(world):
    with Simulation(world, seed=3, noise="none") as sim:
        face_front(sim, "gargamel")
        text = ask(sim, "Hello Gargamel. What do you like in a woman?")
    first = next(p for p in people.LENGTH_PHRASES["long"] if text.startswith(p))
    assert text[len(first) + 1:] in people.HAIR_COLOUR_PHRASES["dark"]


def test_a_check_of_what_was_heard_is_confirmed_or_corrected(world):
    """"Did I hear you right: ...?" restating the truth gets a yes or the answer again; restating
    anything else gets a no and the true answer (anna likes green; gargamel long, dark hair)."""
    right, wrong = set(), set()
    for seed in range(8):
        with Simulation(world, seed=seed, noise="none") as sim:
            face_front(sim, "anna")
            right.add(ask(sim, "Did I hear you right: your favourite colour is green?"))
            wrong.add(ask(sim, "Did I hear you right: your favourite colour is red?"))
            face_front(sim, "gargamel")
            right.add(ask(sim, "Did I hear you right: you like women with long hair?"))
            wrong.add(ask(sim, "Did I hear you right: you like bright hair?"))
    assert right <= set(people.CHECK_YES + people.COLOUR_PHRASES["green"] + people.LENGTH_PHRASES["long"])
    assert right & set(people.CHECK_YES) and right - set(people.CHECK_YES)  # both kinds of yes
    assert all(w.startswith("No. ") for w in wrong)
    assert {w[4:] for w in wrong} <= set(people.COLOUR_PHRASES["green"] + people.HAIR_COLOUR_PHRASES["dark"])


def test_gargamel_needs_the_picture_and_answers_by_approval(tmp_path):
    doc = box_world_doc()
    doc["people"][0]["approves"] = []
    world = load_world(write_world(tmp_path, doc))
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "gargamel")
        assert ask(sim, "Do you like anna?") in people.NO_PICTURE
        sim.robot.show(sim.robot.gallery()[1].face)
        assert ask(sim, "Do you like anna?") in people.NO_APPROVE  # approves: [] says no to all
    world = box_world(tmp_path)  # no approves list: yes to every matching woman
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "gargamel")
        sim.robot.show(sim.robot.gallery()[1].face)
        assert ask(sim, "Do you like anna?") in people.YES_APPROVE


def test_nonsense_is_not_understood_and_transcript_records_both_sides(world):
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "anna")
        reply = ask(sim, "Bleep bloop.")
        assert reply in people.NOT_UNDERSTOOD
        who = [w for _, w, _ in sim.truth.transcript]
    assert who == ["robot", "anna"]


def test_listen_never_blocks_and_reply_takes_time(world):
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "anna")
        t0 = sim.time
        sim.robot.say("What is your favourite colour?")
        assert sim.robot.listen() is None
        while (u := sim.robot.listen()) is None:
            sim.step(0.05)
            assert sim.time - t0 < 10
    assert u.stamp - t0 >= people.speaking_time("What is your favourite colour?") + 0.5


def test_what_people_said_is_recorded_apart_from_what_the_robot_heard(world):
    """``SimTruth.said``: a mishear changes what is heard, not what was said; a paraphrase's hedge
    answers nothing; silence says nothing; a picture counts as shown to the person in front."""
    with Simulation(world, seed=0, noise="none", faults="mishear=1.0") as sim:
        face_front(sim, "anna", dist=0.6)
        heard = ask(sim, "What is your favourite colour?")
        u = sim.truth.said[-1]
        assert u.speaker == "anna" and u.heard == heard and u.text in people.COLOUR_PHRASES["green"]
        assert heard != u.text and u.meaning == (("favourite_colour", "green"),)
        assert sim.truth.transcript[-1][1:] == ("anna", heard)
    with Simulation(world, seed=0, noise="none", faults="silence=1.0") as sim:
        face_front(sim, "anna", dist=0.6)
        assert ask(sim, "What is your favourite colour?") is None and sim.truth.said == []
    with Simulation(world, seed=0, noise="none", faults="paraphrase=1.0") as sim:
        from sim.paraphrases import UNSURE

        face_front(sim, "anna", dist=0.6)
        for _ in range(30):
            ask(sim, "What is your favourite colour?")
        said = sim.truth.said
        assert any(u.text in UNSURE and u.meaning is None for u in said)
        assert all(u.meaning == (("favourite_colour", "green"),) for u in said if u.text not in UNSURE)
    with Simulation(world, seed=0, noise="none") as sim:
        face_front(sim, "anna", dist=0.6)
        sim.robot.show(np.zeros((8, 8), dtype=np.uint8))
        face_front(sim, "anna", dist=2.0)
        sim.robot.show(np.zeros((8, 8), dtype=np.uint8))
        assert [who for _, who in sim.truth.showings] == ["anna", None]
