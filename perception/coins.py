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
3. Blobs: 8-connected components of the surviving pixels with ``min_pixels`` to ``max_pixels``
   pixels and a map-frame extent below ``max_extent`` (a ring lying on the floor, the foot of a
   yellow well, are larger). Each blob is one detection at its pixels' mean map position.

What the detector cannot tell (a coin next to a yellow well's foot) the caller decides from the
map: ``mission.story`` counts only coins away from the well's rim.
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
        floor = np.zeros(mask.shape, dtype=np.uint8)
        floor[rows[low], cols[low]] = 1
        n, labels = cv2.connectedComponents(floor, connectivity=8)
        where = np.full(mask.shape, -1, dtype=np.int64)
        where[rows[low], cols[low]] = np.nonzero(low)[0]
        out = []
        for k in range(1, n):
            idx = where[labels == k]
            if not p.min_pixels <= idx.size <= p.max_pixels:
                continue
            xy = pts[idx, :2]
            if np.ptp(xy[:, 0]) > p.max_extent or np.ptp(xy[:, 1]) > p.max_extent:
                continue
            cx, cy = xy.mean(axis=0)
            out.append(ObjectDetection(stamp=stamp, type="coin", position=(float(cx), float(cy), 0.0),
                                       frame_seq=seq, quality=float(idx.size), extra={"pixels": int(idx.size)}))
        return out
