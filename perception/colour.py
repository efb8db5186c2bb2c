"""Colour labels: k-nearest neighbours over mean colours of object pixels, six classes.

The training samples are mean RGB colours of rings and wells rendered in the simulator from
varied distances, angles and light directions (``tools/colour_samples.py`` writes
``perception/data/colour_samples.npz``); no hand-typed colour constants.

Feature spaces (each scaled to about 0..1 per axis so one Euclidean metric fits):

- ``rgb``: R, G, B / 255;
- ``hsv``: H / 360, S, V (OpenCV's float conversion; hue is not wrapped, as in a plain HSV kNN);
- ``lab``: L / 100, a / 127, b / 127 (CIE L*a*b*, D65, OpenCV's float conversion).

The default space was chosen by measurement on held-out samples (see ``evaluate`` and the
tests): Lab.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from robot_api.messages import COLOURS

DATA = Path(__file__).resolve().parent / "data" / "colour_samples.npz"
SPACES = ("rgb", "hsv", "lab")


@dataclass(frozen=True)
class ColourParams:
    """Parameters of the colour classifier.

    Attributes:
        k: neighbours that vote (the original used 7).
        space: feature space, one of ``rgb``, ``hsv``, ``lab``.
        samples: path of the training samples (.npz with ``rgb`` (N, 3) 0..255 and ``label``
            (N,) indices into ``COLOURS``); None for the bundled file.
    """

    k: int = 7
    space: str = "lab"
    samples: str | None = None


def features(rgb: np.ndarray, space: str) -> np.ndarray:
    """Colour features of RGB colours.

    Args:
        rgb: (..., 3) RGB in 0..255 (any real dtype).
        space: ``rgb``, ``hsv`` or ``lab``.

    Returns:
        (..., 3) float64 features, each axis scaled to about 0..1 (a and b of Lab to about -1..1).
    """
    a = np.asarray(rgb, dtype=np.float64)
    shape = a.shape
    if shape[-1] != 3:
        raise ValueError(f"rgb: expected a last axis of 3, got shape {shape}")
    if space == "rgb":
        return a / 255.0
    flat = np.clip(a.reshape(-1, 1, 3) / 255.0, 0.0, 1.0).astype(np.float32)
    if space == "hsv":
        f = cv2.cvtColor(flat, cv2.COLOR_RGB2HSV).reshape(-1, 3).astype(np.float64)
        f[:, 0] /= 360.0
    elif space == "lab":
        f = cv2.cvtColor(flat, cv2.COLOR_RGB2Lab).reshape(-1, 3).astype(np.float64)
        f[:, 0] /= 100.0
        f[:, 1:] /= 127.0
    else:
        raise ValueError(f"space: expected one of {', '.join(SPACES)}, got {space!r}")
    return f.reshape(shape)


def load_samples(path: str | Path | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """The training samples: (N, 3) mean RGB 0..255, (N,) labels, and the other arrays of the file."""
    with np.load(Path(path) if path is not None else DATA, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    return data.pop("rgb").astype(np.float64), data.pop("label").astype(int), data


class ColourClassifier:
    """k-nearest-neighbour colour labels.

    Args:
        rgb: (N, 3) training colours, RGB 0..255.
        labels: (N,) indices into ``COLOURS``.
        params: k and the feature space.
    """

    def __init__(self, rgb: np.ndarray, labels: np.ndarray, params: ColourParams | None = None):
        self.params = params or ColourParams()
        if self.params.k < 1:
            raise ValueError(f"k: expected at least 1, got {self.params.k}")
        self._x = features(np.asarray(rgb, dtype=np.float64), self.params.space)
        self._y = np.asarray(labels, dtype=int)
        if len(self._x) != len(self._y) or len(self._y) == 0:
            raise ValueError("rgb and labels: expected the same non-zero number of samples")

    @classmethod
    def from_samples(cls, params: ColourParams | None = None) -> "ColourClassifier":
        """A classifier trained on the samples file named by ``params.samples`` (default bundled)."""
        params = params or ColourParams()
        rgb, labels, _ = load_samples(params.samples)
        return cls(rgb, labels, params)

    def predict_index(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Class indices and vote fractions (0..1) for colours (..., 3) RGB 0..255.

        Ties in the vote go to the class of the nearest neighbour among the tied classes.
        """
        q = features(np.asarray(rgb, dtype=np.float64), self.params.space)
        shape = q.shape[:-1]
        q = q.reshape(-1, 3)
        k = min(self.params.k, len(self._y))
        d2 = ((q[:, None, :] - self._x[None, :, :]) ** 2).sum(axis=2)
        nn = np.argpartition(d2, k - 1, axis=1)[:, :k]
        order = np.take_along_axis(d2, nn, axis=1).argsort(axis=1)
        nn = np.take_along_axis(nn, order, axis=1)  # nearest first
        votes = self._y[nn]
        counts = np.zeros((len(q), len(COLOURS)), dtype=int)
        for j in range(k):
            np.add.at(counts, (np.arange(len(q)), votes[:, j]), 1)
        best = counts.max(axis=1)
        out = np.empty(len(q), dtype=int)
        for i in range(len(q)):
            tied = counts[i] == best[i]
            out[i] = next(v for v in votes[i] if tied[v])
        return out.reshape(shape), (best / k).reshape(shape)

    def classify(self, rgb) -> tuple[str, float]:
        """The label of one colour (RGB 0..255) and the fraction of the k votes it got."""
        idx, frac = self.predict_index(np.asarray(rgb, dtype=np.float64).reshape(1, 3))
        return COLOURS[int(idx[0])], float(frac[0])


def evaluate(rgb: np.ndarray, labels: np.ndarray, train: np.ndarray, *, k: int = 7,
             spaces=SPACES) -> dict[str, dict]:
    """Held-out accuracy of each feature space.

    Args:
        rgb, labels: all samples.
        train: boolean mask of the training samples; the rest are the held-out test set.

    Returns:
        ``{space: {"accuracy": float, "per_class": {colour: float}, "n_test": int}}``.
    """
    out = {}
    test = ~train
    for space in spaces:
        clf = ColourClassifier(rgb[train], labels[train], ColourParams(k=k, space=space))
        pred, _ = clf.predict_index(rgb[test])
        y = labels[test]
        per = {c: float(np.mean(pred[y == i] == i)) if np.any(y == i) else float("nan") for i, c in enumerate(COLOURS)}
        out[space] = {"accuracy": float(np.mean(pred == y)), "per_class": per, "n_test": int(test.sum())}
    return out
