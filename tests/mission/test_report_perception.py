"""Perception scoring (mission.report.score_perception): an optimal one-to-one matching gated at
MATCH_RADIUS, so the figures do not depend on the order of the robot's tracks."""

from __future__ import annotations

import itertools

import pytest

from mission.testing import Obj
from mission import report as scoring
from sim.simulator import Simulation
from simworlds import box_world

# two women's faces 0.6 m apart on the north wall (wells may not stand that close), Gargamel on
# the east wall, two wells, the box world's ring
PEOPLE = [
    {"name": "gargamel", "face": 3, "at": {"x": 3.7, "y": 1.5}, "role": "gargamel",
     "prefers": {"hair_length": "long", "hair_colour": "dark"}},
    {"name": "anna", "face": 40, "at": {"x": 2.0, "y": 2.7}, "hair": {"length": "long", "colour": "dark"},
     "favourite_colour": "green", "will_marry": True},
    {"name": "berta", "face": 41, "at": {"x": 2.6, "y": 2.7}, "hair": {"length": "short", "colour": "bright"},
     "favourite_colour": "red", "will_marry": False},
]
WELLS = [{"colour": "green", "at": {"x": 2.5, "y": 1.2}}, {"colour": "red", "at": {"x": 1.4, "y": 1.9}}]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    world = box_world(tmp_path_factory.mktemp("scoring"), people=PEOPLE, cylinders=WELLS)
    with Simulation(world, seed=0, noise="none") as s:
        yield s


def _true(sim, kind, label):
    return next(t for t in scoring.true_objects(sim)[kind] if t["label"] == label)["position"]


def test_a_second_claimant_of_one_object_is_matched_to_the_other_near_one(sim):
    anna, berta = _true(sim, "face", "anna"), _true(sim, "face", "berta")
    assert abs(anna[0] - 2.0) < 1e-6 and abs(berta[0] - 2.6) < 1e-6 and abs(anna[1] - berta[1]) < 1e-6
    y, z = anna[1] - 0.05, anna[2]
    # A: 0.2 m from anna's face, 0.4 m from berta's; B: at anna's face, 0.6 m (beyond the 0.5 m
    # gate) from berta's. Greedy in track order (A then B) gave A anna and B nothing: one false
    # confirmation and berta missed. The best matching: B anna, A berta.
    a = Obj(1, "face", (2.2, y, z), identity="berta")
    b = Obj(2, "face", (2.0, y, z), identity="anna")
    for tracks in ([a, b], [b, a]):
        faces = scoring.score_perception(sim, {"face": tracks})["faces"]
        assert (faces["matched"], faces["false"], faces["missed"]) == (2, 0, 1)  # gargamel not found
        assert faces["identity_accuracy"] == 1.0
        assert faces["position_error_median_m"] == pytest.approx(hypot_mean(0.05, 0.4, 0.05, 0.0), abs=1e-3)


def hypot_mean(dx1, dy1, dx2, dy2):
    import math

    return (math.hypot(dx1, dy1) + math.hypot(dx2, dy2)) / 2


def test_match_objects_gates_and_prefers_more_matches():
    # one claim between two true objects, another only near the first: both get matched
    assert scoring.match_objects([(0.15, 0), (0.0, 0.05)], [(0, 0), (0.4, 0)], 0.35) == [(0, 1, pytest.approx(0.25)),
                                                                                          (1, 0, pytest.approx(0.05))]
    assert scoring.match_objects([(1.0, 0)], [(0, 0)], 0.35) == []  # beyond the gate: no match
    assert scoring.match_objects([], [(0, 0)], 0.35) == [] and scoring.match_objects([(0, 0)], [], 0.35) == []


def test_figures_are_the_same_under_every_order_of_the_tracks(sim):
    anna, berta, garg = (_true(sim, "face", n) for n in ("anna", "berta", "gargamel"))
    green, red = _true(sim, "cylinder", "green"), _true(sim, "cylinder", "red")
    ring = scoring.true_objects(sim)["ring"][0]["position"]

    def near(p, dx, dy, kind, **label):
        return Obj(0, kind, (p[0] + dx, p[1] + dy, p[2]), **label)

    faces = [near(anna, 0.2, -0.05, "face", identity="berta"),  # between anna and berta
             near(anna, 0.0, -0.05, "face", identity="anna"),
             near(berta, 0.1, -0.1, "face", identity="berta"),  # a third claimant of the two
             near(berta, 0.3, -0.3, "face", identity="unknown"),
             near(garg, -0.1, 0.03, "face", identity="gargamel"),
             near(garg, -0.9, 0.0, "face", identity="gargamel")]  # near nothing: false
    cylinders = [near(green, 0.1, 0.0, "cylinder", colour="green"), near(green, -0.2, 0.05, "cylinder", colour="red"),
                 near(red, 0.0, 0.3, "cylinder", colour="red")]
    rings = [near(ring, 0.1, 0.0, "ring", colour="green"), near(ring, -0.2, 0.05, "ring", colour="red")]
    base = scoring.score_perception(sim, {"face": faces, "ring": rings, "cylinder": cylinders})
    assert (base["faces"]["matched"], base["faces"]["false"], base["faces"]["missed"]) == (3, 3, 0)
    assert (base["cylinders"]["matched"], base["cylinders"]["false"]) == (2, 1)
    assert (base["rings"]["matched"], base["rings"]["false"]) == (1, 1)
    for perm in itertools.permutations(faces):  # 720 orders of the faces
        got = scoring.score_perception(sim, {"face": list(perm), "ring": rings, "cylinder": cylinders})
        assert got == base
    for perm in itertools.permutations(cylinders):
        for rperm in (rings, rings[::-1]):
            got = scoring.score_perception(sim, {"face": faces[::-1], "ring": rperm, "cylinder": list(perm)})
            assert got == base
