"""Every detector the mission runs satisfies robot_api.protocol.Detector (the method and its
keyword-only stamp and seq), and answers a frame it cannot use with no detections."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from mission.testing import room_grid
from perception.coins import FloorCoinDetector
from perception.cylinders import CylinderDetector
from perception.faces import FaceDetector
from perception.rings import RingDetector
from robot_api.messages import CameraInfo
from robot_api.protocol import Detector


def detectors():
    info = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
    grid = room_grid()
    return [FaceDetector(info, grid), RingDetector(info, grid), CylinderDetector(info, grid), FloorCoinDetector(info)]


@pytest.mark.parametrize("det", detectors(), ids=lambda d: type(d).__name__)
def test_each_detector_is_a_detector(det):
    assert isinstance(det, Detector)
    params = inspect.signature(det.detect).parameters
    assert list(params)[:3] == ["rgb", "depth", "pose"]
    assert params["stamp"].kind is inspect.Parameter.KEYWORD_ONLY and params["seq"].kind is inspect.Parameter.KEYWORD_ONLY
    h, w = 240, 320
    assert det.detect(np.zeros((h, w, 3), np.uint8), np.full((h, w), np.nan, np.float32), (1.0, 1.0, 0.0),
                      stamp=1.0, seq=3) == []  # no depth at all: nothing seen
