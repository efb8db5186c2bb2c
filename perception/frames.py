"""Frame quality: which RGB and depth frames the detectors must not see.

A camera driver hands out broken frames now and then: empty or truncated buffers, depth that is
almost all NaN (lens covered, too close to a wall, a driver glitch), a stream that stalls and
repeats its last image with fresh stamps (a hung driver), or a depth frame from another capture
than the RGB frame it was paired with (stamped on arrival instead of at capture). These checks
are plain functions on numpy arrays (and on poses and sequence numbers); ``perception.sync.
FrameSync`` applies them and counts what it drops and why.

Conventions: RGB is ``(H, W, 3)`` uint8; depth is ``(H, W)`` float, metres along the optical
axis, NaN (or inf, or <= 0) where there is no return. Poses are ``(x, y, yaw)`` in the map frame
(m, rad).
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass

import numpy as np
from robot_api.geometry import wrap_angle

Pose = tuple[float, float, float]

#: Why a frame or a pair is dropped (the keys of ``FrameSync.dropped`` besides the pairing ones).
BAD_FRAME = "bad_frame"  # empty, truncated, wrong shape or dtype, RGB and depth of different sizes
NAN_DEPTH = "nan_depth"  # (almost) no depth returns
FROZEN = "frozen"  # the same image again although the camera moved: a stalled stream
MISREGISTERED = "misregistered"  # RGB and depth from different captures


@dataclass(frozen=True)
class FrameQualityParams:
    """Thresholds of the frame checks.

    Attributes:
        min_size: smallest usable image side (px); smaller frames are partial or garbage.
        min_finite: smallest fraction of depth pixels with a return (finite, > 0); the simulated
            arena's frames have 0.5 or more (the floor and the walls within range), a frame with
            the lens covered or pressed to a wall has none.
        frozen_motion: a repeated image is a stalled stream once the camera has moved this far
            (m) since the image first came ...
        frozen_turn: ... or turned this much (rad). A repeated image while the robot stands still
            shows the same scene and is kept (a noiseless camera repeats itself legitimately).
        seq_offset: the depth-minus-RGB sequence-number offset of one capture, known for the
            camera (the simulated one numbers the RGB and the depth image of a capture alike,
            lost frames included: 0), or None to learn it as the most common offset of the last
            ``seq_window`` pairs (a learnt offset follows a lasting fault too, a known one not).
        seq_window: how many recent pairs a learnt offset comes from.
        seq_min_pairs: pairs needed before an offset differing from a learnt one counts.
    """

    min_size: int = 16
    min_finite: float = 0.1
    frozen_motion: float = 0.03
    frozen_turn: float = math.radians(2.0)
    seq_offset: int | None = 0
    seq_window: int = 20
    seq_min_pairs: int = 3

    def __post_init__(self):
        if self.min_size < 1:
            raise ValueError(f"min_size: expected >= 1 px, got {self.min_size}")
        if not 0.0 <= self.min_finite <= 1.0:
            raise ValueError(f"min_finite: expected a fraction in [0, 1], got {self.min_finite}")
        if self.frozen_motion < 0 or self.frozen_turn < 0:
            raise ValueError(f"frozen_motion, frozen_turn: expected >= 0, got {self.frozen_motion}, {self.frozen_turn}")
        if self.seq_window < 1 or self.seq_min_pairs < 1:
            raise ValueError(f"seq_window, seq_min_pairs: expected >= 1, got {self.seq_window}, {self.seq_min_pairs}")


def rgb_problem(data, *, min_size: int = 16, shape: tuple[int, int] | None = None) -> str | None:
    """Why an RGB array cannot be used, or None when it can.

    Args:
        data: the frame's pixels, expected ``(H, W, 3)`` uint8.
        min_size: smallest usable H and W (px).
        shape: the expected ``(H, W)`` (the camera's), or None for any size of at least ``min_size``.

    Returns:
        None, or a short reason: "not an array", "dtype ...", "shape ...", "size ...".
    """
    if not isinstance(data, np.ndarray):
        return "not an array"
    if data.dtype != np.uint8:
        return f"dtype {data.dtype}, expected uint8"
    if data.ndim != 3 or data.shape[2] != 3:
        return f"shape {data.shape}, expected (H, W, 3)"
    return _size_problem(data.shape[:2], min_size, shape)


def depth_problem(data, *, min_size: int = 16, shape: tuple[int, int] | None = None) -> str | None:
    """Why a depth array cannot be used, or None when it can (NaN pixels are fine here; see
    ``finite_fraction``).

    Args:
        data: the frame's depths (m), expected ``(H, W)`` floating point.
        min_size: smallest usable H and W (px).
        shape: the expected ``(H, W)``, or None for any size of at least ``min_size``.
    """
    if not isinstance(data, np.ndarray):
        return "not an array"
    if not np.issubdtype(data.dtype, np.floating):
        return f"dtype {data.dtype}, expected floating point"
    if data.ndim != 2:
        return f"shape {data.shape}, expected (H, W)"
    return _size_problem(data.shape, min_size, shape)


def _size_problem(hw, min_size: int, shape) -> str | None:
    h, w = int(hw[0]), int(hw[1])
    if shape is not None and (h, w) != tuple(shape):
        return f"size {h}x{w}, expected {shape[0]}x{shape[1]}"
    if h < min_size or w < min_size:
        return f"size {h}x{w}, expected at least {min_size}x{min_size}"
    return None


def pair_problem(rgb, depth, *, min_size: int = 16, shape: tuple[int, int] | None = None) -> str | None:
    """Why an RGB array and a depth array cannot be used together, or None: either is unusable
    (``rgb_problem``, ``depth_problem``) or their sizes differ (one of them is partial)."""
    why = rgb_problem(rgb, min_size=min_size, shape=shape)
    if why is not None:
        return "rgb " + why
    why = depth_problem(depth, min_size=min_size, shape=shape)
    if why is not None:
        return "depth " + why
    if rgb.shape[:2] != depth.shape:
        return f"rgb {rgb.shape[0]}x{rgb.shape[1]} and depth {depth.shape[0]}x{depth.shape[1]} differ"
    return None


def finite_fraction(depth: np.ndarray) -> float:
    """Fraction of depth pixels with a return (finite and > 0); 0.0 for an empty array."""
    z = np.asarray(depth)
    if z.size == 0:
        return 0.0
    with np.errstate(invalid="ignore"):
        return float(np.count_nonzero(np.isfinite(z) & (z > 0)) / z.size)


def mostly_nan(depth: np.ndarray, *, min_finite: float = 0.1) -> bool:
    """True when fewer than ``min_finite`` of the pixels have a return (see ``finite_fraction``)."""
    return finite_fraction(depth) < min_finite


def same_content(a: np.ndarray, b: np.ndarray) -> bool:
    """True when two frames hold the same pixels: same shape and values, NaN equal to NaN.

    A stalled driver re-sends its buffer unchanged; a live camera's sensor noise makes two
    captures differ somewhere even when nothing moves.
    """
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a is b:
        return True
    if np.issubdtype(a.dtype, np.floating):
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a, b))


def moved(p0: Pose, p1: Pose, *, distance: float, turn: float) -> bool:
    """True when pose ``p1`` lies more than ``distance`` (m) from ``p0`` or is turned more than
    ``turn`` (rad) from it."""
    return (math.hypot(p1[0] - p0[0], p1[1] - p0[1]) > distance
            or abs(wrap_angle(p1[2] - p0[2])) > turn)


class FrozenCheck:
    """One stream's stall detector: a frame whose content equals the previous frame's, while the
    camera has moved since that content first came, is frozen (its content belongs to the old
    pose). Repeats while standing still are not frozen (the scene is the same).

    Args:
        distance: see ``FrameQualityParams.frozen_motion``.
        turn: see ``FrameQualityParams.frozen_turn``.
    """

    def __init__(self, *, distance: float = 0.03, turn: float = math.radians(2.0)):
        self.distance = float(distance)
        self.turn = float(turn)
        self._last: np.ndarray | None = None
        self._since: Pose | None = None  # pose at the first frame of the current run of repeats

    def check(self, data: np.ndarray, pose: Pose) -> bool:
        """True when ``data`` (seen at ``pose``) is a stale repeat. Every frame of the stream
        should pass through here, in order, dropped or not."""
        if self._last is not None and same_content(data, self._last):
            return moved(self._since, pose, distance=self.distance, turn=self.turn)
        self._last, self._since = data, tuple(pose)
        return False


class SeqOffsetCheck:
    """RGB and depth frames of one capture carry sequence numbers a fixed offset apart (each
    stream counts its captures, lost frames included); a pair whose offset differs from the usual
    one joins frames of different captures: its depth is not the RGB's scene although the stamps
    are close (a depth frame stamped on arrival, late).

    Args:
        expected: the camera's known offset, or None to learn the usual offset as the most common
            one over the last ``window`` pairs.
        window: pairs a learnt offset comes from.
        min_pairs: pairs needed before an offset is judged against a learnt one.
    """

    def __init__(self, *, expected: int | None = 0, window: int = 20, min_pairs: int = 3):
        self.expected = None if expected is None else int(expected)
        self._recent: deque[int] = deque(maxlen=int(window))
        self.min_pairs = int(min_pairs)
        self.usual: int | None = self.expected

    def check(self, rgb_seq: int, depth_seq: int) -> bool:
        """True when the pair ``(rgb_seq, depth_seq)`` is misregistered (an unusual offset)."""
        off = int(depth_seq) - int(rgb_seq)
        if self.expected is not None:
            return off != self.expected
        self._recent.append(off)
        counts = Counter(self._recent)
        best = max(counts.values())
        if self.usual is None or counts[self.usual] < best:  # ties keep the offset learnt so far
            self.usual = max((o for o, c in counts.items() if c == best), key=lambda o: -abs(o))
        return len(self._recent) >= self.min_pairs and off != self.usual
