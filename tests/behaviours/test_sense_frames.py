"""Sense's RGB-D loop against a fake camera: bad frames are dropped and counted, the detectors see
only good pairs, and sensing goes on."""

from __future__ import annotations

import numpy as np
import py_trees

from behaviours import keys
from behaviours.sense import Sense
from mission.testing import FakeRobot, FakeTracker, fresh_blackboard, services_for
from robot_api.messages import DepthImage, RgbImage

S = py_trees.common.Status


class CameraRobot(FakeRobot):
    """Captures at 5 Hz: ``frame(k)`` gives capture k's (rgb, depth) arrays; depth 30 ms late."""

    def __init__(self, frame, **kw):
        super().__init__(**kw)
        self.frame = frame
        self._k = 0
        self._queue = []

    def step(self, dt=0.1, n=1):
        super().step(dt, n)
        if round(self.t * 10) % 2 == 0:  # every 0.2 s
            self._k += 1
            rgb, depth = self.frame(self._k)
            self._queue += [RgbImage(self.t, rgb, self._k), DepthImage(self.t + 0.03, depth, self._k)]

    def read_images(self):
        out = [im for im in self._queue if im.stamp <= self.t + 1e-9]
        self._queue = [im for im in self._queue if im.stamp > self.t + 1e-9]
        return out


class CountingDetector:
    def __init__(self):
        self.seen = []

    def detect(self, rgb, depth, pose, *, stamp=0.0, seq=0):
        assert rgb.shape == (240, 320, 3) and depth.shape == (240, 320) and np.isfinite(depth).any()
        self.seen.append(seq)
        return []


def test_bad_frames_are_dropped_counted_and_sensing_goes_on():
    rng = np.random.default_rng(0)

    def frame(k):
        rgb = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
        depth = np.full((240, 320), 2.0, np.float32) + 0.01 * k
        if k == 3:
            depth[:] = np.nan  # no returns at all
        if k == 5:
            rgb = rgb[:120]  # a truncated transfer
        if k == 7:
            rgb, depth = np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.float32)
        return rgb, depth

    bb = fresh_blackboard()
    robot = CameraRobot(frame, pose=(1.0, 1.0, 0.0))
    det = CountingDetector()
    services = services_for(robot, tracker=FakeTracker())
    services.detectors = [det]
    sense = Sense()
    py_trees.trees.setup(sense, robot=robot, services=services)
    bb.set(keys.LOCALIZED, True)
    for _ in range(25):
        sense.tick_once()
        assert sense.status == S.SUCCESS
        robot.step(0.1)
    assert 3 not in det.seen and 5 not in det.seen and 7 not in det.seen
    assert len(det.seen) >= 7 and det.seen == sorted(det.seen)
    stats = services.sync.stats()
    assert stats["dropped"]["nan_depth"] == 1 and stats["dropped"]["bad_frame"] == 3  # rgb 5, rgb 7, depth 7
    assert stats["paired"] == len(det.seen)
    assert services.sync.shape == (240, 320)


def test_pairs_exposed_while_turning_are_counted_as_moved():
    rng = np.random.default_rng(1)
    bb = fresh_blackboard()
    robot = CameraRobot(lambda k: (rng.integers(0, 256, (240, 320, 3), dtype=np.uint8),
                                   np.full((240, 320), 2.0 + 0.01 * k, np.float32)), pose=(1.0, 1.0, 0.0))
    det = CountingDetector()
    services = services_for(robot, tracker=FakeTracker())
    services.detectors = [det]
    sense = Sense()
    py_trees.trees.setup(sense, robot=robot, services=services)
    bb.set(keys.LOCALIZED, True)
    robot.cmd_vel(0.0, 0.5)  # 15 mrad between an RGB exposure and its depth, over the 5 mrad allowed
    for _ in range(15):
        sense.tick_once()
        robot.step(0.1)
    assert det.seen == [] and services.sync.dropped["moved"] >= 5
    assert "camera moved" in services.sync.drops[-1][2]
