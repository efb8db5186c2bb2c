"""Colour kNN: features, votes, and held-out accuracy of the bundled rendered samples."""

from __future__ import annotations

import numpy as np
import pytest

from perception.colour import ColourClassifier, ColourParams, evaluate, features, load_samples
from robot_api.messages import COLOURS


def test_features_scale_and_shape():
    rgb = np.array([[255.0, 0.0, 0.0], [0.0, 0.0, 0.0], [255.0, 255.0, 255.0]])
    assert np.allclose(features(rgb, "rgb")[0], [1, 0, 0])
    hsv = features(rgb, "hsv")
    assert hsv[0] == pytest.approx([0.0, 1.0, 1.0])
    lab = features(rgb, "lab")
    assert lab[1, 0] == pytest.approx(0.0, abs=1e-6) and lab[2, 0] == pytest.approx(1.0, abs=1e-3)
    assert features(np.zeros((4, 5, 3)), "lab").shape == (4, 5, 3)
    with pytest.raises(ValueError):
        features(rgb, "xyz")


def test_knn_votes_and_breaks_ties_by_the_nearest():
    x = np.array([[10, 10, 10]] * 3 + [[250, 250, 250]] * 3 + [[200, 20, 20]], dtype=float)
    y = np.array([0, 0, 0, 1, 1, 1, 2])
    clf = ColourClassifier(x, y, ColourParams(k=3, space="rgb"))
    assert clf.classify((20, 20, 20)) == ("black", 1.0)
    label, frac = ColourClassifier(x, y, ColourParams(k=2, space="rgb")).classify((205, 25, 25))
    assert label == "red" and frac == 0.5  # one red, one other: the nearest decides


def test_bundled_samples_cover_all_classes_and_conditions():
    rgb, y, meta = load_samples()
    assert set(np.unique(y)) == set(range(len(COLOURS)))
    assert len(np.unique(meta["light"])) >= 6 and set(np.unique(meta["kind"])) == {0, 1}
    assert meta["distance"].min() < 0.8 and meta["distance"].max() > 2.5


def test_held_out_accuracy_per_space():
    rgb, y, meta = load_samples()
    res = evaluate(rgb, y, meta["light"] < 6)  # unseen light directions
    assert res["lab"]["accuracy"] >= 0.99
    rng = np.random.default_rng(0)
    train = rng.random(len(y)) < 0.7
    res = evaluate(rgb, y, train)
    assert res["lab"]["accuracy"] >= 0.99
    # imperfect masks (30% background grey mixed in): Lab holds where RGB and HSV slip
    test = ~train
    bg = np.array([140.0, 140.0, 148.0])
    q = np.clip(0.65 * rgb[test] + 0.35 * bg + rng.normal(0, 8, (int(test.sum()), 3)), 0, 255)
    acc = {}
    for s in ("rgb", "hsv", "lab"):
        pred, _ = ColourClassifier(rgb[train], y[train], ColourParams(space=s)).predict_index(q)
        acc[s] = float(np.mean(pred == y[test]))
    assert acc["lab"] >= 0.97 and acc["lab"] >= max(acc["rgb"], acc["hsv"])
