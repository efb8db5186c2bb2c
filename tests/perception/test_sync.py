"""RGB-D pairing (ApproximateTime semantics for two streams) and pose interpolation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.sync import FrameSync, PoseBuffer, SyncParams
from robot_api.messages import DepthImage, RgbImage

def rgb(t):
    """A small RGB frame whose content differs from stamp to stamp (a live camera)."""
    return np.full((16, 16, 3), int(round(t * 100)) % 256, np.uint8)


def depth(t):
    return np.full((16, 16), 1.0 + t, np.float32)


def feed(sync, rgb_stamps, depth_stamps, poses=True):
    events = [(t, "rgb") for t in rgb_stamps] + [(t, "depth") for t in depth_stamps]
    for t, kind in sorted(events):
        if kind == "rgb":
            sync.add_rgb(RgbImage(t, rgb(t)))
        else:
            sync.add_depth(DepthImage(t, depth(t)))
    if poses:
        for k in range(0, 50):  # 0 to 4.9 s, all within the 5 s buffer
            sync.add_pose(k * 0.1, (k * 0.1, 0.0, 0.0))
    return [(round(p.rgb.stamp, 3), round(p.depth.stamp, 3)) for p in sync.pop_pairs()]


def test_pairs_the_simulators_lagged_frames():
    rgb = [0.2 * k for k in range(1, 6)]
    depth = [t + 0.03 for t in rgb]
    pairs = feed(FrameSync(), rgb, depth)
    # the last pair waits for the next RGB frame: a later one could still match its depth better
    assert pairs == [(round(r, 3), round(d, 3)) for r, d in zip(rgb[:-1], depth[:-1])]


def test_each_frame_is_used_once_and_the_closest_wins():
    # depth 0.50 is between rgb 0.45 and 0.52: it goes to 0.52; 0.45 is dropped, not paired late
    s = FrameSync(SyncParams(tolerance=0.05))
    pairs = feed(s, [0.45, 0.52, 0.9], [0.50, 0.95])
    assert pairs == [(0.52, 0.5)]
    assert s.dropped["rgb"] == 1
    s.add_rgb(RgbImage(1.2, rgb(1.2)))
    assert [(p.rgb.stamp, p.depth.stamp) for p in s.pop_pairs()] == [(0.9, 0.95)]


def test_frames_beyond_tolerance_are_dropped():
    s = FrameSync(SyncParams(tolerance=0.02))
    pairs = feed(s, [1.0, 2.0, 3.0, 4.0], [1.05, 2.01, 3.1, 4.0])
    assert pairs == [(2.0, 2.01), (4.0, 4.0)]
    assert s.dropped["rgb"] == 2 and s.dropped["depth"] == 2


def test_out_of_order_frames_are_dropped_and_queues_bounded():
    s = FrameSync(SyncParams(queue_size=3))
    for t in (1.0, 1.2, 1.4, 1.6, 1.8):
        s.add_rgb(RgbImage(t, rgb(t)))
    s.add_rgb(RgbImage(1.5, rgb(1.5)))  # older than the newest: unusable
    assert s.pending()[0] == 3 and s.dropped["rgb"] == 3


def test_pairs_wait_for_the_pose_and_get_it_interpolated():
    s = FrameSync()
    for t in (1.0, 1.2):
        s.add_rgb(RgbImage(t, rgb(t)))
        s.add_depth(DepthImage(t + 0.03, depth(t + 0.03)))
    s.add_pose(0.9, (0.0, 0.0, 0.0))
    assert s.pop_pairs() == []  # no pose at 1.0 yet
    s.add_pose(1.1, (1.0, 2.0, 0.4))
    (p,) = s.pop_pairs()
    assert p.pose == pytest.approx((0.5, 1.0, 0.2))
    assert p.depth_pose == pytest.approx((0.65, 1.3, 0.26))
    assert p.skew == pytest.approx(0.03)


def test_pair_older_than_the_pose_buffer_is_dropped():
    s = FrameSync(SyncParams(pose_buffer=1.0))
    for k in range(40):
        s.add_pose(k * 0.1, (0.0, 0.0, 0.0))
    s.add_rgb(RgbImage(1.0, rgb(1.0))); s.add_depth(DepthImage(1.0, depth(1.0))); s.add_rgb(RgbImage(1.2, rgb(1.2)))
    assert s.pop_pairs() == [] and s.dropped["no_pose"] == 1


def test_yaw_interpolates_along_the_shortest_arc():
    b = PoseBuffer(max_gap=1.5)
    b.add(0.0, (0.0, 0.0, math.pi - 0.1))
    b.add(1.0, (0.0, 0.0, -math.pi + 0.1))
    assert abs(b.at(0.5)[2]) == pytest.approx(math.pi)
    assert b.at(0.25)[2] == pytest.approx(math.pi - 0.05)
    assert b.at(-0.1) is None and b.at(1.1) is None
    b.add(3.0, (1.0, 0.0, 0.0))
    assert b.at(2.0) is None  # gap over max_gap
