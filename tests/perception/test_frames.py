"""Frame quality checks on synthetic arrays, FrameSync dropping bad frames and going on, and the
detectors on degenerate frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception import frames
from perception.frames import FrameQualityParams, FrozenCheck, SeqOffsetCheck
from perception.sync import FrameSync, SyncParams
from robot_api.messages import CameraInfo, DepthImage, RgbImage

H, W = 24, 32


def live_rgb(k: int) -> np.ndarray:
    """A frame with sensor noise: every capture differs."""
    return np.random.default_rng(k).integers(0, 256, (H, W, 3), dtype=np.uint8)


def live_depth(k: int, finite: float = 1.0) -> np.ndarray:
    z = 1.0 + 0.01 * np.random.default_rng(1000 + k).standard_normal((H, W)).astype(np.float32)
    z[: int(round(H * (1.0 - finite)))] = np.nan  # the top rows without a return
    return z


# ------------------------------------------------------------------ the functions


def test_rgb_and_depth_problems():
    assert frames.rgb_problem(live_rgb(0)) is None
    assert frames.depth_problem(live_depth(0)) is None
    assert "size 0x0" in frames.rgb_problem(np.zeros((0, 0, 3), np.uint8))
    assert "size 0x32" in frames.depth_problem(np.zeros((0, W), np.float32))
    assert "shape" in frames.rgb_problem(np.zeros((H, W), np.uint8))  # grey, not RGB
    assert "shape" in frames.rgb_problem(np.zeros((H, W, 4), np.uint8))
    assert "dtype" in frames.rgb_problem(np.zeros((H, W, 3), np.float32))
    assert "dtype" in frames.depth_problem(np.zeros((H, W), np.uint16))
    assert "shape" in frames.depth_problem(np.zeros((H, W, 1), np.float32))
    assert frames.rgb_problem(None) == "not an array"
    assert "at least 16x16" in frames.rgb_problem(np.zeros((3, 3, 3), np.uint8))
    assert frames.rgb_problem(np.zeros((3, 3, 3), np.uint8), min_size=2) is None
    # a truncated frame: fewer rows than the camera's
    assert "expected 24x32" in frames.depth_problem(live_depth(0)[:10], shape=(H, W))


def test_pair_problem_names_the_partial_stream():
    assert frames.pair_problem(live_rgb(0), live_depth(0)) is None
    assert "differ" in frames.pair_problem(live_rgb(0), live_depth(0)[:20])
    assert frames.pair_problem(live_rgb(0)[:20], live_depth(0)) == "rgb 20x32 and depth 24x32 differ"
    assert frames.pair_problem(np.zeros((0, 0, 3), np.uint8), live_depth(0)).startswith("rgb size")
    assert frames.pair_problem(live_rgb(0), np.zeros((H, W), np.int32)).startswith("depth dtype")


def test_finite_fraction_and_mostly_nan():
    z = np.full((10, 10), np.nan, np.float32)
    assert frames.finite_fraction(z) == 0.0 and frames.mostly_nan(z)
    z[:5] = 2.0
    assert frames.finite_fraction(z) == 0.5 and not frames.mostly_nan(z)
    z[:5] = np.inf  # inf and zero are no returns either
    z[5] = 0.0
    z[6, :3] = 1.5
    assert frames.finite_fraction(z) == pytest.approx(0.03)
    assert frames.mostly_nan(z) and not frames.mostly_nan(z, min_finite=0.02)
    assert frames.finite_fraction(np.zeros((0, 0), np.float32)) == 0.0


def test_same_content():
    a = live_depth(0, finite=0.5)
    assert frames.same_content(a, a.copy())  # NaN equals NaN
    b = a.copy()
    b[-1, -1] += 1e-3
    assert not frames.same_content(a, b)
    assert not frames.same_content(a, a[:-1])
    assert frames.same_content(live_rgb(3), live_rgb(3)) and not frames.same_content(live_rgb(3), live_rgb(4))
    assert not frames.same_content(np.zeros((2, 2), np.uint8), np.zeros((2, 2), np.float32))


def test_moved():
    assert not frames.moved((0, 0, 0), (0.01, 0.0, 0.01), distance=0.03, turn=0.035)
    assert frames.moved((0, 0, 0), (0.05, 0.0, 0.0), distance=0.03, turn=0.035)
    assert frames.moved((0, 0, math.pi - 0.01), (0, 0, -math.pi + 0.05), distance=0.03, turn=0.035)  # across +-pi
    assert not frames.moved((0, 0, math.pi - 0.01), (0, 0, -math.pi + 0.01), distance=0.03, turn=0.035)


def test_frozen_check_repeats_only_count_once_the_camera_moved():
    f = FrozenCheck(distance=0.03, turn=math.radians(2))
    img = live_rgb(0)
    assert not f.check(img, (0, 0, 0))
    assert not f.check(img.copy(), (0.01, 0, 0))  # standing still, a noiseless camera: the same scene
    assert f.check(img.copy(), (0.2, 0, 0))  # the robot drove on, the image did not change: stale
    assert f.check(img.copy(), (0.4, 0, 0))
    assert not f.check(live_rgb(1), (0.4, 0, 0))  # the stream lives again
    assert not f.check(live_rgb(2), (0.6, 0, 0))


def test_seq_offset_check_with_the_cameras_known_offset():
    c = SeqOffsetCheck(expected=0)
    assert not c.check(1, 1) and c.check(3, 2)  # depth 2 paired with rgb 3: two captures
    # a lasting lag (most pairs crossed) does not become "usual"
    assert all(c.check(k + 1, k) for k in range(50)) and not c.check(60, 60)


def test_seq_offset_check_learns_the_usual_offset():
    c = SeqOffsetCheck(expected=None, window=10, min_pairs=3)
    assert [c.check(k, k) for k in range(1, 6)] == [False] * 5
    assert c.check(7, 6)  # depth 6 paired with rgb 7: two captures
    assert not c.check(8, 8)
    c2 = SeqOffsetCheck(expected=None, window=6, min_pairs=3)  # counters a fixed offset apart are fine
    assert not any(c2.check(k, k + 100) for k in range(10))
    # a lasting shift (a driver that numbers only delivered frames lost one) is learnt again
    shifted = [c2.check(k, k + 99) for k in range(10, 20)]
    assert shifted[:3] == [True] * 3 and not any(shifted[4:])


def test_params_are_checked_at_the_boundary():
    for bad in (dict(min_size=0), dict(min_finite=1.5), dict(frozen_motion=-1.0), dict(seq_window=0)):
        with pytest.raises(ValueError):
            FrameQualityParams(**bad)


# ------------------------------------------------------------------ FrameSync drops and goes on


#: the ApproximateTime (stamp) pairing, whose drop semantics these tests pin down
STAMP = SyncParams(pair_by_seq=False)


def run_stream(sync: FrameSync, n: int, *, rgb_of=None, depth_of=None, seq_of=None, pose_of=None, dt=0.2):
    """Feed n captures (RGB at k * dt, depth 30 ms later) with poses every 0.1 s; return the
    stamps (rounded) of the pairs handed out."""
    rgb_of = rgb_of or (lambda k: live_rgb(k))
    depth_of = depth_of or (lambda k: live_depth(k))
    seq_of = seq_of or (lambda k: (k, k))
    pose_of = pose_of or (lambda t: (0.0, 0.0, 0.0))
    out = []
    for k in range(1, n + 1):
        t = k * dt
        rs, ds = seq_of(k)
        sync.add_rgb(RgbImage(t, rgb_of(k), rs))
        sync.add_depth(DepthImage(t + 0.03, depth_of(k), ds))
        for j in range(3):
            tp = t - 0.1 + 0.1 * j
            sync.add_pose(tp, pose_of(tp))
        out += [round(p.stamp, 3) for p in sync.pop_pairs()]
    return out


def test_good_frames_all_pass():
    s = FrameSync(STAMP)
    pairs = run_stream(s, 10, pose_of=lambda t: (0.5 * t, 0.0, 0.0))
    assert len(pairs) == 9 and s.stats() == {"paired": 9, "dropped": {}}


def test_mostly_nan_depth_is_dropped_and_counted():
    s = FrameSync(STAMP)
    pairs = run_stream(s, 10, depth_of=lambda k: live_depth(k, finite=0.05 if k in (3, 4) else 0.6))
    assert 0.6 not in pairs and 0.8 not in pairs and len(pairs) == 7
    assert s.dropped["nan_depth"] == 2
    assert s.drops[-1][1] == "nan_depth" and "% of the depth has a return" in s.drops[-1][2]


def test_a_stalled_camera_is_dropped_while_the_robot_moves_and_kept_while_it_stands():
    frozen_from = 4
    rgb_of = lambda k: live_rgb(min(k, frozen_from))  # noqa: E731 - the driver hangs at capture 4
    depth_of = lambda k: live_depth(min(k, frozen_from))  # noqa: E731
    moving = FrameSync(STAMP)
    pairs = run_stream(moving, 10, rgb_of=rgb_of, depth_of=depth_of, pose_of=lambda t: (0.5 * t, 0.0, 0.0))
    assert pairs == [0.2, 0.4, 0.6, 0.8]  # the repeats of capture 4 (0.1 m apart) are stale
    assert moving.dropped["frozen"] == 5 and "rgb and depth repeated" in moving.drops[-1][2]
    still = FrameSync(STAMP)
    assert len(run_stream(still, 10, rgb_of=rgb_of, depth_of=depth_of)) == 9  # same scene: kept
    assert still.dropped["frozen"] == 0


def test_a_frozen_depth_stream_alone_is_caught():
    s = FrameSync(STAMP)
    pairs = run_stream(s, 8, depth_of=lambda k: live_depth(min(k, 2)), pose_of=lambda t: (0.0, 0.0, 0.3 * t))
    assert pairs == [0.2, 0.4] and s.dropped["frozen"] == 5 and "depth repeated" in s.drops[-1][2]


def test_pairs_of_two_captures_are_misregistered():
    # depth 5 is late: stamped on arrival, it is paired with RGB 6 (the stamps agree, the scenes not)
    s = FrameSync(STAMP)
    pairs = run_stream(s, 10, seq_of=lambda k: (k, k - 1 if k == 6 else k))
    assert 1.2 not in pairs and len(pairs) == 8 and s.dropped["misregistered"] == 1
    assert "offset -1, usually 0" in s.drops[-1][2]


def test_stamps_too_far_apart_are_not_paired():
    s = FrameSync(SyncParams(pair_by_seq=False, tolerance=0.05))
    for k in range(1, 6):
        s.add_rgb(RgbImage(0.2 * k, live_rgb(k), k))
        s.add_depth(DepthImage(0.2 * k + (0.09 if k == 3 else 0.03), live_depth(k), k))  # depth 3 is 90 ms late
        s.add_pose(0.2 * k, (0.0, 0.0, 0.0))
    stamps = [round(p.stamp, 3) for p in s.pop_pairs()]
    assert 0.6 not in stamps and s.dropped["rgb"] >= 1 and s.dropped["depth"] >= 1


def test_unusable_arrays_are_dropped_on_arrival_and_the_pipeline_goes_on():
    s = FrameSync(SyncParams(pair_by_seq=False, shape=(H, W)))
    bad = {2: np.zeros((0, 0, 3), np.uint8), 4: live_rgb(4)[:10], 6: live_rgb(6)[..., 0]}
    pairs = run_stream(s, 10, rgb_of=lambda k: bad.get(k, live_rgb(k)))
    assert len(pairs) == 6 and s.dropped["bad_frame"] == 3  # their depth partners go unpaired
    assert s.dropped["depth"] == 3
    s2 = FrameSync(STAMP)  # no camera shape given: a partial depth is caught by its RGB partner's size
    pairs = run_stream(s2, 6, depth_of=lambda k: live_depth(k)[:20] if k == 3 else live_depth(k))
    assert 0.6 not in pairs and s2.dropped["bad_frame"] == 1 and "differ" in s2.drops[-1][2]


def test_drop_log_is_bounded_and_callers_count_their_own_reasons():
    s = FrameSync(SyncParams(pair_by_seq=False, drop_log=3))
    for k in range(5):
        s.drop("moved", k, "the camera moved between RGB and depth")
    assert s.dropped["moved"] == 5 and len(s.drops) == 3 and s.drops[0][0] == 2.0


# ------------------------------------------------------------------ detectors never crash


@pytest.fixture(scope="module")
def detectors():
    from mission.testing import room_grid
    from perception.cylinders import CylinderDetector
    from perception.faces import FaceDetector
    from perception.rings import RingDetector

    info = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.1, 0.0, 0.35))
    grid = room_grid()
    return [FaceDetector(info, grid, ()), RingDetector(info, grid), CylinderDetector(info, grid)]


@pytest.mark.parametrize("case", ["all_nan", "all_inf", "zero_depth", "one_return", "black_rgb"])
def test_detectors_survive_frames_without_depth(detectors, case):
    rgb = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    z = {"all_nan": np.full((240, 320), np.nan), "all_inf": np.full((240, 320), np.inf),
         "zero_depth": np.zeros((240, 320)), "black_rgb": np.full((240, 320), np.nan),
         "one_return": np.where(np.arange(240 * 320).reshape(240, 320) == 12345, 1.0, np.nan)}[case].astype(np.float32)
    if case == "black_rgb":
        rgb = np.zeros_like(rgb)
    for det in detectors:
        assert det.detect(rgb, z, (1.0, 1.0, 0.0)) == []


def test_degenerate_frames_never_reach_the_detectors(detectors):
    """Zero-size, partial, grey and tiny frames are dropped by FrameSync; what it hands out the
    detectors take without an exception."""
    rgb = np.random.default_rng(1).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    z = np.full((240, 320), 2.0, np.float32)
    cases = [(np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.float32)), (rgb[:100], z[:100]), (rgb, z[:100]),
             (rgb[:100], z), (rgb[:3, :3], z[:3, :3]), (rgb[..., 0].copy(), z), (rgb, np.full((240, 320), np.nan)),
             (rgb, z)]
    s = FrameSync(SyncParams(pair_by_seq=False, shape=(240, 320)))
    seen = 0
    for k, (a, b) in enumerate(cases, start=1):
        s.add_rgb(RgbImage(0.2 * k, np.ascontiguousarray(a), k))
        s.add_depth(DepthImage(0.2 * k + 0.03, np.ascontiguousarray(b, dtype=np.float32) + 0.001 * k, k))
        s.add_pose(0.2 * k + 0.1, (1.0, 1.0, 0.0))
        s.add_pose(0.2 * k - 0.1, (1.0, 1.0, 0.0))
        for pair in s.pop_pairs():
            for det in detectors:
                det.detect(pair.rgb.data, pair.depth.data, pair.pose)
            seen += 1
    s.add_rgb(RgbImage(1.8, rgb, 100))  # a newer RGB frame releases the last pair
    seen += len(s.pop_pairs())
    assert seen == 1  # only the last good pair
    assert s.dropped["bad_frame"] >= 5 and s.dropped["nan_depth"] == 1


def test_pairing_by_capture_number_survives_a_lagging_depth_stream():
    # depth frames stamped on arrival, 60-180 ms late and jittered: by stamp they would meet the
    # wrong RGB frame (or none); by capture number each meets its own
    s = FrameSync()  # pair_by_seq is the default
    lags = [0.06, 0.18, 0.12, 0.09, 0.17, 0.06, 0.15, 0.11]
    for k in range(1, 9):
        t = 0.2 * k
        s.add_rgb(RgbImage(t, live_rgb(k), k))
        s.add_depth(DepthImage(t + 0.03 + lags[k - 1], live_depth(k), k))
        for j in range(4):
            s.add_pose(t - 0.1 + 0.1 * j, (0.0, 0.0, 0.0))
    pairs = s.pop_pairs()
    assert [p.rgb.seq for p in pairs] == [p.depth.seq for p in pairs] == list(range(1, 9))
    assert s.stats() == {"paired": 8, "dropped": {}}


def test_pairing_by_capture_number_drops_only_the_frame_whose_partner_was_lost():
    s = FrameSync()
    for k in range(1, 7):
        if k != 3:
            s.add_rgb(RgbImage(0.2 * k, live_rgb(k), k))
        if k != 5:
            s.add_depth(DepthImage(0.2 * k + 0.03, live_depth(k), k))
        for j in range(3):
            s.add_pose(0.2 * k - 0.1 + 0.1 * j, (0.0, 0.0, 0.0))
    s.add_pose(1.35, (0.0, 0.0, 0.0))
    assert [p.rgb.seq for p in s.pop_pairs()] == [1, 2, 4, 6]
    assert s.dropped["rgb"] == 1 and s.dropped["depth"] == 1  # RGB 5 and depth 3, alone
