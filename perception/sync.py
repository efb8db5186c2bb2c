"""Pairing RGB and depth frames by stamp, with the pose estimate at the image stamp.

RGB and depth frames arrive with their own stamps. ``FrameSync`` pairs them with the semantics
of ROS ``message_filters``' ApproximateTime policy, specialised to two streams:

- every frame is used at most once, and pairs come out in time order (both frames of a pair are
  newer than both frames of the previous pair);
- a pair is only formed from frames within ``tolerance`` of each other; a frame that cannot be
  paired any more (or that a better-matching frame has overtaken) is dropped, never paired late;
- a pair is only emitted once it is known to be the best one: the earlier frame's stream must
  hold a newer frame that is no closer to the later one. This is the same one-frame latency the
  ROS policy has (it waits until every queue holds a frame beyond the pivot);
- the queues are bounded (``queue_size`` per stream, oldest dropped first).

Each pair then gets the pose estimate interpolated at the RGB stamp (and at the depth stamp)
from a buffer of stamped poses: linear in x and y, shortest arc in yaw. A pair waits until the
pose buffer reaches its stamps; one older than the buffer's oldest pose is dropped.

Bad frames are dropped on the way (``perception.frames``), and the pipeline goes on: an unusable
array (empty, truncated, wrong shape or dtype) on arrival; then, per pair, RGB and depth of
different sizes, a stalled stream (the same image again although the camera moved), a pair of two
captures (an unusual sequence-number offset: depth stamped late) and depth with (almost) no
returns. ``dropped`` counts every drop by reason and ``drops`` keeps the latest ones with their
stamps and details, for a report.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field

from perception import frames
from perception.frames import FrameQualityParams
from robot_api.messages import DepthImage, RgbImage
from robot_api.geometry import wrap_angle

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class SyncParams:
    """Parameters of ``FrameSync``.

    Attributes:
        tolerance: largest stamp difference (s) of a pair (ROS: max_interval_duration). The
            simulator's depth lags RGB by 30 ms; frames come at 5 Hz (200 ms apart).
        queue_size: frames kept per stream while waiting for a partner.
        pose_buffer: seconds of poses kept for interpolation.
        pose_max_gap: poses further apart than this (s) are not interpolated between.
        pose_extrapolation: how far (s) past the newest pose a stamp may lie and still get it
            (held, not extrapolated); 0 waits for a newer pose.
        quality: thresholds of the frame checks (``perception.frames``).
        shape: the camera's ``(H, W)``; frames of another size are dropped (None: any size, as
            long as RGB and depth agree).
        drop_log: how many of the latest drops ``FrameSync.drops`` keeps.
        pair_by_seq: where both frames carry capture numbers (``seq`` > 0: the camera numbers
            the RGB and the depth image of one capture alike), pair by that number instead of by
            stamp (ROS ExactTime on the frame counter): a depth frame stamped late (on arrival, a
            lagging driver) still meets its own RGB frame, never another capture's. Frames without
            numbers are paired by stamp.
    """

    tolerance: float = 0.05
    queue_size: int = 10
    pose_buffer: float = 5.0
    pose_max_gap: float = 0.5
    pose_extrapolation: float = 0.0
    quality: FrameQualityParams = field(default_factory=FrameQualityParams)
    shape: tuple[int, int] | None = None
    drop_log: int = 50
    pair_by_seq: bool = True


@dataclass(frozen=True, eq=False)
class FramePair:
    """An RGB frame and its depth frame, with the pose estimate (map frame) at each stamp."""

    rgb: RgbImage
    depth: DepthImage
    pose: Pose  # at rgb.stamp
    depth_pose: Pose  # at depth.stamp

    @property
    def stamp(self) -> float:
        return self.rgb.stamp

    @property
    def skew(self) -> float:
        """depth.stamp - rgb.stamp (s)."""
        return self.depth.stamp - self.rgb.stamp


class PoseBuffer:
    """Stamped poses (map frame), interpolated linearly in x, y and along the shortest arc in yaw."""

    def __init__(self, *, horizon: float = 5.0, max_gap: float = 0.5, extrapolation: float = 0.0):
        self._t: list[float] = []
        self._p: list[Pose] = []
        self.horizon = float(horizon)
        self.max_gap = float(max_gap)
        self.extrapolation = float(extrapolation)

    def __len__(self) -> int:
        return len(self._t)

    @property
    def oldest(self) -> float:
        return self._t[0] if self._t else math.inf

    @property
    def newest(self) -> float:
        return self._t[-1] if self._t else -math.inf

    def add(self, stamp: float, pose: Pose) -> None:
        """Add a pose at ``stamp`` (s). Out-of-order poses are inserted in order; a pose at an
        existing stamp replaces it. Poses older than ``horizon`` before the newest are forgotten."""
        stamp = float(stamp)
        pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        i = bisect.bisect_left(self._t, stamp)
        if i < len(self._t) and self._t[i] == stamp:
            self._p[i] = pose
        else:
            self._t.insert(i, stamp)
            self._p.insert(i, pose)
        cut = bisect.bisect_left(self._t, self._t[-1] - self.horizon)
        if cut > 0:
            del self._t[:cut], self._p[:cut]

    def at(self, stamp: float) -> Pose | None:
        """The pose at ``stamp``, or None where the buffer does not cover it (before the oldest
        pose, after the newest beyond ``extrapolation``, or across a gap over ``max_gap``)."""
        t = self._t
        if not t or stamp < t[0]:
            return None
        if stamp >= t[-1]:
            return self._p[-1] if stamp - t[-1] <= self.extrapolation else None
        i = bisect.bisect_right(t, stamp)
        t0, t1 = t[i - 1], t[i]
        p0, p1 = self._p[i - 1], self._p[i]
        if stamp == t0:
            return p0
        if t1 - t0 > self.max_gap:
            return None
        a = (stamp - t0) / (t1 - t0)
        dyaw = wrap_angle(p1[2] - p0[2])
        return (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), wrap_angle(p0[2] + a * dyaw))


class FrameSync:
    """Pairs RGB and depth frames (ApproximateTime, two streams) and attaches interpolated poses.

    Feed it with ``add_rgb``, ``add_depth`` and ``add_pose`` in any interleaving (each stream's
    own stamps must increase), then call ``pop_pairs()`` for the pairs that are ready; every pair
    it returns has passed the frame checks.

    ``dropped`` counts by reason: ``rgb`` / ``depth`` (frames of that stream that could not be
    paired: out of order, over the queue, no partner within the tolerance), ``no_pose``, and the
    frame checks' ``bad_frame``, ``frozen``, ``misregistered``, ``nan_depth``; callers add their
    own reasons with ``drop()``. ``paired`` counts the pairs handed out.
    """

    def __init__(self, params: SyncParams | None = None):
        self.params = params or SyncParams()
        p = self.params
        self._rgb: deque[RgbImage] = deque()
        self._depth: deque[DepthImage] = deque()
        self._ready: deque[tuple[RgbImage, DepthImage]] = deque()
        self.poses = PoseBuffer(horizon=p.pose_buffer, max_gap=p.pose_max_gap, extrapolation=p.pose_extrapolation)
        self.dropped = {"rgb": 0, "depth": 0, "no_pose": 0, frames.BAD_FRAME: 0, frames.FROZEN: 0,
                        frames.MISREGISTERED: 0, frames.NAN_DEPTH: 0}
        self.drops: deque[tuple[float, str, str]] = deque(maxlen=p.drop_log)  # (stamp, reason, detail)
        self.paired = 0
        self.shape = p.shape  # the camera's (H, W); a caller that knows it may set it
        q = p.quality
        self._frozen = {"rgb": frames.FrozenCheck(distance=q.frozen_motion, turn=q.frozen_turn),
                        "depth": frames.FrozenCheck(distance=q.frozen_motion, turn=q.frozen_turn)}
        self._seq = frames.SeqOffsetCheck(expected=q.seq_offset, window=q.seq_window, min_pairs=q.seq_min_pairs)

    def drop(self, reason: str, stamp: float = math.nan, detail: str = "") -> None:
        """Count one dropped frame or pair under ``reason`` (logged with its stamp and detail)."""
        self.dropped[reason] = self.dropped.get(reason, 0) + 1
        self.drops.append((float(stamp), reason, detail))

    def stats(self) -> dict:
        """Pairs handed out and drops by reason (the reasons that never happened left out)."""
        return {"paired": self.paired, "dropped": {k: v for k, v in self.dropped.items() if v}}

    # ------------------------------------------------------------------ input
    def add_rgb(self, image: RgbImage) -> None:
        why = frames.rgb_problem(image.data, min_size=self.params.quality.min_size, shape=self.shape)
        if why is not None:
            self.drop(frames.BAD_FRAME, image.stamp, f"rgb {getattr(image, 'seq', 0)}: {why}")
            return
        self._push(self._rgb, image, "rgb")

    def add_depth(self, image: DepthImage) -> None:
        why = frames.depth_problem(image.data, min_size=self.params.quality.min_size, shape=self.shape)
        if why is not None:
            self.drop(frames.BAD_FRAME, image.stamp, f"depth {getattr(image, 'seq', 0)}: {why}")
            return
        self._push(self._depth, image, "depth")

    def add(self, image: RgbImage | DepthImage) -> None:
        """Add a frame of either kind (as ``Robot.read_images`` returns them)."""
        if isinstance(image, DepthImage):
            self.add_depth(image)
        else:
            self.add_rgb(image)

    def add_pose(self, stamp: float, pose: Pose) -> None:
        """Add the pose estimate (map frame) at ``stamp``."""
        self.poses.add(stamp, pose)

    def _push(self, q: deque, image, kind: str) -> None:
        if q and image.stamp <= q[-1].stamp:
            self.dropped[kind] += 1  # out of order or repeated: it cannot be used
            return
        q.append(image)
        while len(q) > self.params.queue_size:
            q.popleft()
            self.dropped[kind] += 1

    # ------------------------------------------------------------------ output
    def pop_pairs(self) -> list[FramePair]:
        """The pairs ready now (oldest first), each with the poses at its stamps."""
        self._match()
        out: list[FramePair] = []
        while self._ready:
            rgb, depth = self._ready[0]
            newest = max(rgb.stamp, depth.stamp)
            if min(rgb.stamp, depth.stamp) < self.poses.oldest:
                self._ready.popleft()
                self.dropped["no_pose"] += 1
                continue
            if newest > self.poses.newest + self.params.pose_extrapolation:
                break  # wait for the pose estimate to catch up
            p_rgb, p_depth = self.poses.at(rgb.stamp), self.poses.at(depth.stamp)
            self._ready.popleft()
            if p_rgb is None or p_depth is None:
                self.dropped["no_pose"] += 1
                continue
            why = self._quality(rgb, depth, p_rgb, p_depth)
            if why is not None:
                self.drop(*why)
                continue
            self.paired += 1
            out.append(FramePair(rgb, depth, p_rgb, p_depth))
        return out

    def _quality(self, rgb: RgbImage, depth: DepthImage, p_rgb: Pose, p_depth: Pose):
        """None for a good pair, else ``(reason, stamp, detail)``. Every check sees every pair (the
        stall and offset checks keep state)."""
        q = self.params.quality
        frozen = [kind for kind, im, pose in (("rgb", rgb, p_rgb), ("depth", depth, p_depth))
                  if self._frozen[kind].check(im.data, pose)]
        cross = self._seq.check(rgb.seq, depth.seq)
        seqs = f"rgb {rgb.seq}, depth {depth.seq}"
        why = frames.pair_problem(rgb.data, depth.data, min_size=q.min_size, shape=self.shape)
        if why is not None:
            return frames.BAD_FRAME, rgb.stamp, f"{seqs}: {why}"
        if frozen:
            return frames.FROZEN, rgb.stamp, f"{seqs}: {' and '.join(frozen)} repeated after the camera moved"
        if cross:
            return frames.MISREGISTERED, rgb.stamp, f"{seqs}: offset {depth.seq - rgb.seq}, usually {self._seq.usual}"
        fin = frames.finite_fraction(depth.data)
        if fin < q.min_finite:
            return frames.NAN_DEPTH, rgb.stamp, f"{seqs}: {100 * fin:.0f} % of the depth has a return"
        return None

    def _match(self) -> None:
        tol = self.params.tolerance
        rgb, depth = self._rgb, self._depth
        while rgb and depth:
            if self.params.pair_by_seq and rgb[0].seq > 0 and depth[0].seq > 0:
                a, b = rgb[0].seq, depth[0].seq
                if a == b:
                    self._emit()
                elif a < b:  # its depth frame never came (lost): this RGB frame has no partner
                    rgb.popleft()
                    self.dropped["rgb"] += 1
                else:
                    depth.popleft()
                    self.dropped["depth"] += 1
                continue
            rgb_first = rgb[0].stamp <= depth[0].stamp
            early, late = (rgb, depth) if rgb_first else (depth, rgb)
            kind = "rgb" if rgb_first else "depth"
            e, l = early[0].stamp, late[0].stamp
            if l - e > tol:  # no later frame of `late` can come closer to early[0]
                early.popleft()
                self.dropped[kind] += 1
                continue
            if len(early) < 2:
                if l == e:
                    self._emit()
                    continue
                break  # a newer early frame could still match late[0] better: wait
            e1 = early[1].stamp
            if e1 - l < l - e:  # early[1] matches late[0] better (or lies before it)
                early.popleft()
                self.dropped[kind] += 1
                continue
            self._emit()

    def _emit(self) -> None:
        self._ready.append((self._rgb.popleft(), self._depth.popleft()))

    def pending(self) -> tuple[int, int, int]:
        """(rgb frames, depth frames, pairs waiting for a pose) held now."""
        return len(self._rgb), len(self._depth), len(self._ready)
