"""Robustifier: streams of noisy detections with outliers, confirmation once, merging and
separation by distance and identity, weighted and circular means, votes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.robustifier import Robustifier, RobustifierParams, TypeParams, circular_mean
from robot_api.messages import ObjectDetection
from robot_api.geometry import wrap_angle


def det(kind, pos, *, t=0.0, seq=0, approach=None, colour=None, identity=None, score=None, quality=1.0, image=None):
    return ObjectDetection(stamp=t, type=kind, position=tuple(pos), approach=approach, colour_label=colour,
                           identity=identity, identity_score=score, quality=quality, frame_seq=seq, image=image)


def test_confirmed_once_after_the_threshold_then_updated():
    rb = Robustifier()
    announced = []
    for k in range(8):
        t, newly = rb.add(det("ring", (1.0 + 0.002 * k, 2.0, 0.4), t=0.2 * k, seq=k, colour="red"))
        if newly:
            announced.append((k, t.id))
    assert announced == [(2, 0)]  # rings confirm after 3 sightings, announced exactly once
    (t,) = rb.confirmed("ring")
    assert t.count == 8 and t.position[0] == pytest.approx(1.007, abs=1e-9)


def test_detections_of_one_frame_count_once():
    rb = Robustifier()
    for k in range(5):
        rb.add(det("cylinder", (0.0, 0.0, 0.2), t=1.0, seq=7))
    (t,) = rb.tracks()
    assert t.count == 1 and not t.confirmed


def test_noisy_stream_with_outliers_averages_to_the_truth():
    rng = np.random.default_rng(0)
    truth = np.array([2.0, -1.0, 0.35])
    rb = Robustifier()
    for k in range(60):
        p = truth + rng.normal(0.0, 0.02, 3)
        if k % 10 == 3:  # a tenth of the detections are 0.3 m off (within the merge distance)
            p = truth + np.array([0.3, 0.1, 0.0])
        rb.add(det("face", p, t=0.2 * k, seq=k, identity="anna", score=0.9))
    (t,) = rb.tracks("face")
    assert np.linalg.norm(np.array(t.position) - truth) < 0.01  # the outliers do not count
    assert t.spread < 0.05 and t.identity == "anna"


def test_quality_weighted_mean_not_a_running_blend():
    rb = Robustifier()
    rb.add(det("ring", (1.0, 0.0, 0.4), t=0, seq=0, quality=1.0))
    rb.add(det("ring", (1.1, 0.0, 0.4), t=1, seq=1, quality=1.0))
    rb.add(det("ring", (1.05, 0.0, 0.4), t=2, seq=2, quality=2.0))
    (t,) = rb.tracks()
    assert t.position[0] == pytest.approx((1.0 + 1.1 + 2 * 1.05) / 4)  # a 50/50 blend would give 1.0625


def test_neighbours_at_the_generator_spacing_stay_apart():
    rng = np.random.default_rng(1)
    rb = Robustifier()
    spacing = {"face": 1.2, "ring": 0.8, "cylinder": 1.04}
    for kind, s in spacing.items():
        for k in range(20):
            for j, x in enumerate((0.0, s)):
                p = np.array([x, 5.0 * len(kind), 0.3]) + rng.normal(0.0, 0.03, 3)
                rb.add(det(kind, p, t=0.1 * k, seq=2 * k + j))
        assert len(rb.tracks(kind)) == 2, kind
        xs = sorted(t.position[0] for t in rb.tracks(kind))
        assert xs == pytest.approx([0.0, s], abs=0.03)


def test_two_coins_that_bounced_out_alike_stay_two_and_one_coin_stays_one():
    # coin_bounce, seed 3: the second coin out of the blue well lay 7.5 cm from the first, and the
    # toss check took it for the first one (one track) and the toss for a hit
    rng = np.random.default_rng(2)
    rb = Robustifier()
    for k in range(12):
        rb.add(det("coin", np.array([-0.97, 1.63, 0.0]) + rng.normal(0.0, 0.01, 3) * (1, 1, 0), t=0.2 * k, seq=k))
    assert len(rb.tracks("coin")) == 1  # one coin seen at 1 cm scatter (the detector's, plus the pose's)
    for k in range(12, 24):
        rb.add(det("coin", np.array([-1.04, 1.595, 0.0]) + rng.normal(0.0, 0.01, 3) * (1, 1, 0), t=0.2 * k, seq=k))
    assert len(rb.tracks("coin")) == 2
    assert sorted(t.position[0] for t in rb.tracks("coin")) == pytest.approx([-1.04, -0.97], abs=0.01)


def test_confident_identities_keep_close_faces_apart():
    rb = Robustifier()
    for k in range(5):
        rb.add(det("face", (0.0, 0.0, 0.3), t=k, seq=2 * k, identity="anna", score=0.9))
        rb.add(det("face", (0.4, 0.0, 0.3), t=k, seq=2 * k + 1, identity="berta", score=0.9))
    assert sorted(t.identity for t in rb.tracks("face")) == ["anna", "berta"]


def test_duplicate_tracks_merge_when_they_come_together():
    p = RobustifierParams(ring=TypeParams(merge_distance=0.4, confirm_count=3))
    rb = Robustifier(p)
    rb.add(det("ring", (0.0, 0.0, 0.4), t=0, seq=0))
    rb.add(det("ring", (0.7, 0.0, 0.4), t=1, seq=1))
    assert len(rb.tracks()) == 2
    # detections in between pull the first track toward the second until they merge
    for k in range(2, 8):
        rb.add(det("ring", (0.36, 0.0, 0.4), t=k, seq=k))
    assert len(rb.tracks()) == 1
    assert rb.tracks()[0].count == 8


def test_approach_headings_average_on_the_circle():
    assert circular_mean(np.array([math.pi - 0.1, -math.pi + 0.1]), np.ones(2)) == pytest.approx(math.pi)
    rb = Robustifier()
    for k, yaw in enumerate((3.1, -3.1, 3.0, -3.0)):
        rb.add(det("face", (1.0, 1.0, 0.3), t=k, seq=k, approach=(1.5, 1.0 + 0.01 * k, yaw)))
    (t,) = rb.tracks()
    assert abs(wrap_angle(t.approach[2] - math.pi)) < 1e-9
    assert t.approach[:2] == pytest.approx((1.5, 1.015))


def test_colour_and_identity_votes():
    rb = Robustifier()
    labels = ["green"] * 5 + ["white"] * 3 + ["yellow"]
    for k, lab in enumerate(labels):
        rb.add(det("cylinder", (3.0, 3.0, 0.2), t=k, seq=k, colour=lab))
    (t,) = rb.tracks("cylinder")
    assert t.colour == "green" and t.colour_votes["white"] == pytest.approx(3.0)
    rb2 = Robustifier()
    for k, (name, s) in enumerate([("unknown", 0.3), ("unknown", 0.4), ("cilka", 0.8), ("unknown", 0.2)]):
        rb2.add(det("face", (0.0, 0.0, 0.3), t=k, seq=k, identity=name, score=s))
    assert rb2.tracks()[0].identity == "cilka"


def test_best_image_is_kept():
    rb = Robustifier()
    for k, q in enumerate((0.5, 0.9, 0.7)):
        rb.add(det("face", (0.0, 0.0, 0.3), t=k, seq=k, quality=q, image=np.full((4, 4), k, np.uint8)))
    assert int(rb.tracks()[0].image[0, 0]) == 1


def test_bad_input_is_refused():
    rb = Robustifier()
    with pytest.raises(ValueError):
        rb.add(det("poster", (0, 0, 0)))
    with pytest.raises(ValueError):
        rb.add(det("ring", (float("nan"), 0, 0)))


def test_snapshots_are_cached_until_the_track_changes():
    rb = Robustifier()
    for k in range(3):
        rb.add(det("ring", (1.0 + 0.01 * k, 2.0, 0.5), t=k, seq=k, colour="red"))
    a = rb.tracks("ring")[0]
    assert rb.tracks("ring")[0] is a and rb.get(a.id) is a  # nothing changed: the same snapshot
    fresh = rb._build_snapshot(rb._tracks[0])
    assert fresh.position == a.position and fresh.approach == a.approach and fresh.colour_votes == a.colour_votes
    rb.add(det("ring", (1.1, 2.0, 0.5), t=9, seq=9, colour="blue"))
    b = rb.tracks("ring")[0]
    assert b is not a and b.count == 4 and b.colour_votes["blue"] > 0 and b.position != a.position
    # a merge of duplicates changes the kept track too
    rb2 = Robustifier()
    rb2.add(det("face", (0.0, 0.0, 0.3), t=0, seq=0))
    rb2.add(det("face", (0.8, 0.0, 0.3), t=1, seq=1))
    before = {t.id: t for t in rb2.tracks()}
    rb2.add(det("face", (0.4, 0.0, 0.3), t=2, seq=2))
    rb2.add(det("face", (0.45, 0.0, 0.3), t=3, seq=3))
    after = rb2.tracks()
    assert all(t is not before.get(t.id) for t in after)
