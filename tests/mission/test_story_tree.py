"""The whole mission tree against fakes: each branch of the story, tick by tick to its outcome.

The fake robot is kinematic, its localizer exact and its tracker hands out the objects of a
script; people answer from the script when the robot stands in front of them. What is under test
is the tree: the order of the jobs, the guards, the preemption, the bookkeeping of the story.
"""

from __future__ import annotations

import math

import py_trees

from behaviours import keys
from mission.testing import FakeRobot, FakeTracker, Obj, Person, fresh_blackboard, services_for
from mission.tree import create_root
from robot_api.messages import GalleryEntry

import numpy as np

FACE = np.zeros((25, 25), dtype=np.uint8)
GALLERY = (GalleryEntry("gargamel", FACE, "gargamel"), GalleryEntry("anna", FACE, "woman", "long", "dark"),
           GalleryEntry("bella", FACE, "woman", "long", "dark"), GalleryEntry("cora", FACE, "woman", "short", "bright"),
           GalleryEntry("dora", FACE, "woman", "long", "dark"))


def face(i, name, x, y, nx, ny):
    return Obj(i, "face", (x, y, 0.35), (x + 0.5 * nx, y + 0.5 * ny, math.atan2(-ny, -nx)), identity=name, image=FACE)


def world_objects(colours=("green", "blue")):
    objs = [face(1, "gargamel", 1.5, 3.9, 0, -1), face(2, "anna", 4.5, 3.9, 0, -1), face(3, "bella", 5.9, 2.0, -1, 0),
            face(4, "cora", 0.1, 2.0, 1, 0)]
    i = 10
    for k, c in enumerate(colours):  # a ring on the south wall and a well in the room, per colour
        x = 2.0 + 1.6 * k
        objs.append(Obj(i, "ring", (x, 0.18, 0.4), (x, 0.52, 0.0), colour=c))
        objs.append(Obj(i + 1, "cylinder", (x, 2.0, 0.2), (x, 1.5, math.pi / 2), colour=c))
        i += 2
    return objs


def people(anna: dict, bella: dict | None = None, gargamel: dict | None = None):
    g = {"long or short": "The longer the better.", "dark or bright": "Raven hair, like the night.",
         "like her": "Yes, she is lovely."}
    g.update(gargamel or {})
    ps = [Person("gargamel", (1.5, 3.9), (0, -1), g), Person("anna", (4.5, 3.9), (0, -1), anna)]
    if bella is not None:
        ps.append(Person("bella", (5.9, 2.0), (-1, 0), bella))
    return ps


def run_story(objs, ps, *, max_ticks=8000, budget=900.0):
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY, people=ps)
    robot.arm.hook_height = 0.38
    services = services_for(robot, tracker=FakeTracker(objs))
    root = create_root(time_budget=budget)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(timeout=15, robot=robot, services=services)
    for _ in range(max_ticks):
        tree.tick()
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    return bb, robot


def test_success_path():
    bb, robot = run_story(world_objects(), people({"favourite colour": "Emerald, like the forest.", "marry": "Yes!"}))
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert bb.get(keys.COIN) == "green" and bb.get(keys.RING) == "green"
    assert len(robot.arm.released) == 1 and robot.shown  # a coin, and her picture shown to Gargamel
    said = " ".join(robot.said)
    assert said.index("long or short") < said.index("favourite colour") < said.index("like her") < said.index("marry")


def test_refusal_moves_on_to_the_next_woman():
    bb, robot = run_story(world_objects(), people({"favourite colour": "Green.", "marry": "No, I don't know him well enough."},
                                                  {"favourite colour": "Blue.", "marry": "I know it's sudden, but yes."}))
    assert bb.get(keys.OUTCOME) == ("success", "bella said yes")
    assert bb.get(keys.REJECTED) == {"anna": "she refused"}
    assert len(robot.arm.released) == 2  # a coin for each: green, then blue
    # anna's green ring went back on its peg (not on the floor), where the hook can take it again
    assert (robot.arm.hung, robot.arm.dropped) == (1, 0)
    assert bb.get(keys.DROPPED) == [(3.6, 0.18)]  # only bella's blue ring is off its wall
    assert bb.get(keys.RING) == "blue"


def test_a_held_ring_is_kept_while_the_next_woman_may_still_prove_infeasible():
    # anna (green) refuses with the green ring on the hook; bella wants blue, and there is a blue
    # ring but no blue well; dora wants green. The green ring must still be on the hook for dora:
    # dropped for bella (approved, her ring known) it would lie on the floor, out of the hook's reach
    objs = [o for o in world_objects() if not (o.type == "cylinder" and o.colour == "blue")]
    objs.append(face(5, "dora", 5.9, 0.8, -1, 0))
    ps = people({"favourite colour": "Green.", "marry": "No, I don't know him well enough."},
                {"favourite colour": "Blue.", "marry": "Yes."})
    ps.append(Person("dora", (5.9, 0.8), (-1, 0), {"favourite colour": "Green, like grass.", "marry": "Yes, gladly."}))
    bb, robot = run_story(objs, ps)
    assert bb.get(keys.OUTCOME) == ("success", "dora said yes")
    assert bb.get(keys.REJECTED) == {"anna": "she refused", "bella": "no well of colour blue in the arena"}
    assert robot.arm.dropped == 0 and bb.get(keys.RING) == "green"
    assert len(robot.arm.released) == 1  # the coin in the green well counts for dora too


def test_gargamels_no_removes_her():
    ps = people({"favourite colour": "Green.", "marry": "Yes."}, {"favourite colour": "Blue.", "marry": "Yes."},
                gargamel={"like her": "Nope, find me someone else."})
    bb, robot = run_story(world_objects(), ps, max_ticks=4000)
    assert bb.get(keys.OUTCOME)[0] == "failure"
    assert bb.get(keys.REJECTED) == {"anna": "gargamel does not like her", "bella": "gargamel does not like her"}
    assert bb.get(keys.OUTCOME)[1] == ("gargamel approves of no woman "
                                       "(gargamel does not like anna; gargamel does not like bella)")
    assert not robot.arm.released  # no coin for a woman he does not want


def test_missing_ring_colour_is_said_and_the_story_goes_on():
    objs = world_objects(colours=("green",))
    ps = people({"favourite colour": "Crimson, like a rose.", "marry": "Yes."}, {"favourite colour": "Green.", "marry": "Yes!"})
    bb, robot = run_story(objs, ps)
    assert bb.get(keys.REJECTED) == {"anna": "no ring of colour red in the arena"}
    assert bb.get(keys.OUTCOME) == ("success", "bella said yes")
    assert any("no ring of colour red in the arena" in e for _, e in bb.get(keys.EVENTS))
    # with no red ring known, Gargamel was not asked about anna and no coin went into a red well
    # (the exploration searched for the ring first; the fakes know the whole arena at once)
    assert not any("This is anna" in s for s in robot.said)
    assert len(robot.arm.released) == 1 and bb.get(keys.COINED) == ["green"]


def test_nobody_willing_ends_in_failure_with_the_reason():
    ps = people({"favourite colour": "Green.", "marry": "Never!"}, {"favourite colour": "Blue.", "marry": "Certainly not."})
    bb, robot = run_story(world_objects(), ps)
    assert bb.get(keys.OUTCOME) == ("failure", "no willing woman (anna refused; bella refused)")
    assert set(bb.get(keys.REJECTED).values()) == {"she refused"}


def test_time_budget_ends_the_mission():
    bb, robot = run_story(world_objects(), people({"favourite colour": "Green.", "marry": "Yes!"}), budget=20.0)
    status, reason = bb.get(keys.OUTCOME)
    assert status == "failure" and reason.startswith("time budget exceeded (")  # with what it was at
    assert "gargamel" in reason or "courting" in reason
    assert robot.t <= 21.0 and robot.cmd == (0.0, 0.0)


def test_a_confirmed_face_without_a_name_is_worth_one_closer_look():
    from story.looks import open_sightings

    bb = fresh_blackboard()
    unnamed = face(7, "unknown", 3.0, 3.9, 0, -1)
    bb.set(keys.FACES, [face(1, "gargamel", 1.5, 3.9, 0, -1), unnamed])
    bb.set(keys.SIGHTINGS, [])
    assert [t.id for t in open_sightings(bb)] == [7]
    bb.set(keys.CHECKED, {7})  # looked at once: not again
    assert open_sightings(bb) == []


def test_the_weaker_of_two_faces_with_one_name_is_worth_one_closer_look():
    """Each person has one face: two confirmed faces named anna means one is misnamed (on the
    --hard seed 2 arena Gargamel's face on a post was taken for another's, and he was "not
    found"). The one with fewer votes for the name gets a frontal look, once."""
    from dataclasses import replace as _replace

    from story.looks import open_sightings

    bb = fresh_blackboard()
    strong = _replace(face(2, "anna", 4.5, 3.9, 0, -1), identity_votes={"anna": 6.0})
    weak = _replace(face(8, "anna", 0.1, 3.0, 1, 0), identity_votes={"anna": 2.5, "gargamel": 2.0})
    bb.set(keys.FACES, [face(3, "bella", 5.9, 2.0, -1, 0), strong, weak])
    bb.set(keys.SIGHTINGS, [])
    assert [t.id for t in open_sightings(bb)] == [8]
    bb.set(keys.CHECKED, {8})
    assert open_sightings(bb) == []
