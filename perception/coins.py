"""Coins lying on the floor: small golden blobs whose depth puts them at floor height.

A coin tossed at a well that bounced out lies on the floor beside it. The robot checks a toss by
looking at the floor around the well: this detector finds coins there.

Method, per registered RGB-D pair:

1. Colour: pixels whose hue is golden (OpenCV hue ``hue_range``, 0..180), saturated and bright
   enough (``min_saturation``, ``min_value``). The wells and rings painted yellow share the hue;
   what sets a coin apart is where it lies and its size.
2. Depth: those pixels back-projected into the map frame (the pose of the pair) must lie within
   ``max_height`` of the floor and nearer than ``max_range`` (a 2.4 cm coin is a few pixels at
   1.5 m).
3. Blobs: 8-connected components of the golden pixels (at any height), gaps of up to
   ``group_gap`` pixels closed. A coin is a component
   that lies on the floor as a whole: at least ``min_floor_fraction`` of its pixels within
   ``max_height`` of the floor (the bottom edge of a cardboard box, whose brown shares the hue, is
   a strip of floor-height pixels joined to the box's face above it: one component, mostly
   above the floor, not a coin; fresh seeds under ``blocked_path`` saw rows of "coins" along
   every box and tossed their coins again for them). Of those, the ones with ``min_pixels`` to
   ``max_pixels`` floor pixels and a map-frame extent below ``max_extent`` (a ring lying on the
   floor, the foot of a yellow well, are larger). Each blob is one detection at its floor pixels'
   mean map position.

What the detector cannot tell (a coin next to a yellow well's foot) the caller decides from the
map: ``story.people`` counts only coins away from the well's rim.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception import camera
from robot_api.messages import CameraInfo, ObjectDetection


@dataclass(frozen=True)
class CoinParams:
    """Parameters (metres, pixels; hue in OpenCV's 0..180)."""

    hue_range: tuple[int, int] = (17, 32)
    min_saturation: int = 120
    min_value: int = 90
    max_height: float = 0.015  # a coin is 4 mm thick; depth noise at 1.5 m is about 4 mm
    max_range: float = 1.8
    min_pixels: int = 3
    max_pixels: int = 300
    max_extent: float = 0.06  # m: a coin is 2.4 cm across
    min_floor_fraction: float = 0.8  # of a golden component's pixels at floor height: a coin, not a taller thing's foot
    group_gap: int = 2  # px: golden pixels this close belong to one component


def golden_mask(rgb: np.ndarray, params: CoinParams | None = None) -> np.ndarray:
    """Pixels of a golden colour (bool, H x W) in an RGB image (uint8, H x W x 3)."""
    p = params or CoinParams()
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    return (h >= p.hue_range[0]) & (h <= p.hue_range[1]) & (s >= p.min_saturation) & (v >= p.min_value)


class FloorCoinDetector:
    """Finds coins on the floor in registered RGB-D pairs (``detect`` as the other detectors).

    Args:
        info: the camera's intrinsics and mount.
        params: detector parameters.
    """

    def __init__(self, info: CameraInfo, params: CoinParams | None = None):
        self.info = info
        self.params = params or CoinParams()

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray, pose, *, stamp: float = 0.0,
               seq: int = 0) -> list[ObjectDetection]:
        """Coins on the floor seen in one pair: ``ObjectDetection`` of type ``coin`` at floor
        height (z = 0) in the map frame, ``quality`` the blob's pixel count."""
        p = self.params
        if rgb is None or depth is None or rgb.shape[:2] != depth.shape[:2] or depth.size == 0:
            return []
        mask = golden_mask(rgb, p)
        z = np.asarray(depth, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            mask &= np.isfinite(z) & (z < p.max_range)
        if not mask.any():
            return []
        rows, cols = np.nonzero(mask)
        pts = camera.pixel_to_map(cols, rows, z[rows, cols], self.info, pose)
        low = np.abs(pts[:, 2]) <= p.max_height
        if not low.any():
            return []
        # grouped over a small gap (p.group_gap pixels): sensor noise leaves a box face at the edge of
        # the golden hues speckled, its floor-height bottom row apart from the rest
        k = 2 * p.group_gap + 1
        grouped = cv2.dilate(mask.astype(np.uint8), np.ones((k, k), np.uint8)) if p.group_gap else mask.astype(np.uint8)
        n, labels = cv2.connectedComponents(grouped, connectivity=8)
        comp = labels[rows, cols]  # the component of each golden pixel
        total = np.bincount(comp, minlength=n)
        on_floor = np.bincount(comp[low], minlength=n)
        order = np.argsort(comp[low], kind="stable")
        low_idx = np.nonzero(low)[0][order]
        starts = np.concatenate(([0], np.cumsum(on_floor)))
        out = []
        for k in range(1, n):
            if not p.min_pixels <= on_floor[k] <= p.max_pixels or on_floor[k] < p.min_floor_fraction * total[k]:
                continue
            idx = low_idx[starts[k]:starts[k + 1]]
            xy = pts[idx, :2]
            if np.ptp(xy[:, 0]) > p.max_extent or np.ptp(xy[:, 1]) > p.max_extent:
                continue
            cx, cy = xy.mean(axis=0)
            out.append(ObjectDetection(stamp=stamp, type="coin", position=(float(cx), float(cy), 0.0),
                                       frame_seq=seq, quality=float(idx.size), extra={"pixels": int(idx.size)}))
        return out
