"""The robustifier: per object type, detections are merged into tracks, confirmed after enough
sightings, averaged properly and voted on (report section 2.6, improved).

- **Merge.** A detection joins the nearest track of its type whose position lies within
  ``merge_distance`` (map frame, x-y); a face with a confident identity never joins a track
  confidently voted for another person. Otherwise it starts a new track. Two tracks of a type
  whose positions come within ``merge_distance`` of each other are merged (a duplicate started
  by an early, poor detection).
- **Average.** Position and approach pose are quality-weighted means (``ObjectDetection.quality``)
  over the track's samples, after an outlier cut: samples farther than ``outlier_distance`` from
  the weighted coordinate-wise median do not count (the original blended each detection 50/50
  with the previous mean, so the last detection always had half the say). Approach headings are
  averaged on the circle (``atan2`` of the weighted sums of sin and cos).
- **Vote.** Colour labels and identities are voted, each vote weighted by the detection's
  quality (identities also by their score); ``unknown`` identities vote only where no known
  name has a vote.
- **Confirm.** A track is confirmed once it has ``confirm_count`` sightings from distinct
  frames. ``Robustifier.add`` reports a newly confirmed track exactly once; afterwards the
  track keeps updating (``tracks()`` returns fresh snapshots).

Merge distances: the world generator keeps faces (and face-like posters) 1.2 m apart, rings and
ring pictures 0.8 m, and wells at least 0.8 m of passage apart (1.04 m between centres). A
detection of one object must never fall within the merge distance of a neighbour's track, so the
defaults are about half those spacings (0.6, 0.4, 0.5 m), with far more room than the measured
detection errors (centimetres).

Frames: positions ``(x, y, z)`` and approach poses ``(x, y, yaw)`` in the map frame (m, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from robot_api.messages import ObjectDetection

from robot_api.geometry import wrap_angle

UNKNOWN = "unknown"


@dataclass(frozen=True)
class TypeParams:
    """Per-type parameters.

    Attributes:
        merge_distance: a detection joins a track within this x-y distance (m).
        confirm_count: sightings (distinct frames) that confirm a track.
        outlier_distance: samples farther than this (m) from the track's weighted median do
            not count in its mean.
        max_samples: samples kept per track (the lowest-quality ones are dropped first).
    """

    merge_distance: float
    confirm_count: int
    outlier_distance: float = 0.25
    max_samples: int = 200


@dataclass(frozen=True)
class RobustifierParams:
    """Parameters of the robustifier, by object type (``face``, ``ring``, ``cylinder``).

    The original merged faces within 1.2 m, rings 0.8 m and cylinders 0.5 m and confirmed after
    4, 3 and 5 detections; the merge distances here are half the generator's spacings (see the
    module docstring). ``identity_threshold``: a face's identity counts as confident (it keeps
    faces of different people apart) from this score.
    """

    face: TypeParams = TypeParams(merge_distance=0.6, confirm_count=4)
    ring: TypeParams = TypeParams(merge_distance=0.4, confirm_count=3, outlier_distance=0.15)
    cylinder: TypeParams = TypeParams(merge_distance=0.5, confirm_count=5, outlier_distance=0.15)
    # coins on the floor: 2.4 cm across, found to 2 cm; two coins lie 2.4 cm apart or more (centres),
    # and two that bounced out of one well the same way lay 7.5 cm apart (coin_bounce, seed 3): at
    # 0.08 they were one track, the second miss was never noticed
    coin: TypeParams = TypeParams(merge_distance=0.05, confirm_count=2, outlier_distance=0.04)
    identity_threshold: float = 0.75

    def for_type(self, kind: str) -> TypeParams:
        try:
            return getattr(self, kind)
        except AttributeError:
            raise ValueError(f"object type: expected face, ring, cylinder or coin, got {kind!r}") from None


@dataclass(frozen=True, eq=False)
class TrackedObject:
    """A snapshot of one tracked object (map frame).

    Attributes:
        id: unique per robustifier, in order of creation.
        type: ``face``, ``ring`` or ``cylinder``.
        count: sightings (distinct frames) merged so far.
        confirmed: whether ``count`` has reached the type's threshold.
        position: the quality-weighted mean position (m), outliers cut.
        approach: the mean approach pose ``(x, y, yaw)`` (heading averaged on the circle), or
            None where no detection had one.
        colour: the colour label with the most votes, or None.
        colour_votes: label -> summed vote weight.
        identity: the identity with the most votes (faces), ``unknown``, or None.
        identity_votes: name -> summed vote weight.
        image: the crop of the best-quality detection (faces: the picture shown to Gargamel).
        spread: RMS distance (m) of the counted samples from the mean position.
        first_seen, last_seen: stamps (s) of the first and the latest detection.
        colour_rgb: the weighted mean RGB of the detections' colours, or None.
    """

    id: int
    type: str
    count: int
    confirmed: bool
    position: tuple[float, float, float]
    approach: tuple[float, float, float] | None
    colour: str | None
    colour_votes: dict
    identity: str | None
    identity_votes: dict
    image: np.ndarray | None
    spread: float
    first_seen: float
    last_seen: float
    colour_rgb: tuple[float, float, float] | None = None


@dataclass(eq=False)
class _Track:
    id: int
    type: str
    positions: list = field(default_factory=list)  # (x, y, z)
    weights: list = field(default_factory=list)
    approaches: list = field(default_factory=list)  # (x, y, yaw) or None, parallel to positions
    rgbs: list = field(default_factory=list)  # (r, g, b, weight)
    colour_votes: dict = field(default_factory=dict)
    identity_votes: dict = field(default_factory=dict)
    frames: set = field(default_factory=set)
    best_quality: float = -math.inf
    image: np.ndarray | None = None
    confirmed: bool = False
    first_seen: float = math.inf
    last_seen: float = -math.inf
    # cached estimate
    position: np.ndarray | None = None
    spread: float = 0.0
    counted: np.ndarray | None = None
    # bumped whenever the track changes; the snapshot is cached per version
    version: int = 0
    snap: tuple | None = None  # (version, TrackedObject)

    @property
    def count(self) -> int:
        return len(self.frames)

    def identity(self) -> str | None:
        return _vote_identity(self.identity_votes)


def _vote(votes: dict) -> str | None:
    if not votes:
        return None
    return max(sorted(votes), key=lambda k: votes[k])


def _vote_identity(votes: dict) -> str | None:
    known = {k: v for k, v in votes.items() if k != UNKNOWN}
    if known:
        return _vote(known)
    return UNKNOWN if votes else None


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The weighted median of 1-D values (the smallest value with half the weight at or below)."""
    order = np.argsort(values)
    v, w = values[order], weights[order]
    c = np.cumsum(w)
    return float(v[int(np.searchsorted(c, 0.5 * c[-1]))])


def circular_mean(angles: np.ndarray, weights: np.ndarray) -> float:
    """The weighted mean direction of angles (rad), wrapped to (-pi, pi]."""
    return wrap_angle(math.atan2(float((weights * np.sin(angles)).sum()), float((weights * np.cos(angles)).sum())))


class Robustifier:
    """Detections in, tracked objects out.

    Args:
        params: per-type merge distances, confirmation counts and outlier cuts.
    """

    def __init__(self, params: RobustifierParams | None = None):
        self.params = params or RobustifierParams()
        self._tracks: list[_Track] = []
        self._next_id = 0

    # ------------------------------------------------------------------ input
    def add(self, det: ObjectDetection) -> tuple[TrackedObject, bool]:
        """Merge one detection.

        Returns:
            ``(track, newly_confirmed)``: a snapshot of the track it joined (or started) and
            whether this detection confirmed it (True exactly once per track).
        """
        tp = self.params.for_type(det.type)
        pos = np.asarray(det.position, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"detection position: expected 3 finite numbers, got {det.position!r}")
        track = self._match(det, pos, tp)
        if track is None:
            track = _Track(self._next_id, det.type)
            self._next_id += 1
            self._tracks.append(track)
        self._absorb(track, det, pos, tp)
        track = self._merge_duplicates(track, tp)
        newly = False
        if not track.confirmed and track.count >= tp.confirm_count:
            track.confirmed = True
            track.version += 1
            newly = True
        return self._snapshot(track), newly

    def update(self, detections: Iterable[ObjectDetection]) -> list[TrackedObject]:
        """Merge a batch of detections; returns the tracks they newly confirmed (in order)."""
        out = []
        for d in detections:
            t, newly = self.add(d)
            if newly:
                out.append(t)
        if out:  # a later detection of the batch may have updated an announced track
            fresh = {t.id: t for t in self.tracks()}
            out = [fresh.get(t.id, t) for t in out]
        return out

    # ------------------------------------------------------------------ output
    def tracks(self, kind: str | None = None, *, confirmed_only: bool = False) -> list[TrackedObject]:
        """Snapshots of the tracks (optionally of one type, optionally only confirmed ones)."""
        return [self._snapshot(t) for t in self._tracks
                if (kind is None or t.type == kind) and (t.confirmed or not confirmed_only)]

    def confirmed(self, kind: str | None = None) -> list[TrackedObject]:
        """Snapshots of the confirmed tracks."""
        return self.tracks(kind, confirmed_only=True)

    def get(self, track_id: int) -> TrackedObject | None:
        for t in self._tracks:
            if t.id == track_id:
                return self._snapshot(t)
        return None

    def forget(self, track_id: int) -> bool:
        """Drop a track (for example a woman who refused); True if it existed."""
        for i, t in enumerate(self._tracks):
            if t.id == track_id:
                del self._tracks[i]
                return True
        return False

    # ------------------------------------------------------------------ internals
    def _match(self, det: ObjectDetection, pos: np.ndarray, tp: TypeParams) -> _Track | None:
        best, best_d = None, math.inf
        confident = (det.type == "face" and det.identity not in (None, UNKNOWN)
                     and (det.identity_score or 0.0) >= self.params.identity_threshold)
        for t in self._tracks:
            if t.type != det.type or t.position is None:
                continue
            d = float(np.hypot(*(t.position[:2] - pos[:2])))
            if d >= tp.merge_distance or d >= best_d:
                continue
            if confident:
                other = t.identity()
                if other not in (None, UNKNOWN, det.identity) and t.identity_votes.get(other, 0.0) > \
                        t.identity_votes.get(det.identity, 0.0):
                    continue
            best, best_d = t, d
        return best

    def _absorb(self, t: _Track, det: ObjectDetection, pos: np.ndarray, tp: TypeParams) -> None:
        w = float(det.quality) if det.quality is not None and math.isfinite(det.quality) and det.quality > 0 else 1e-3
        t.positions.append(pos)
        t.weights.append(w)
        ok = det.approach is not None and all(math.isfinite(v) for v in det.approach)
        t.approaches.append((float(det.approach[0]), float(det.approach[1]), float(det.approach[2])) if ok else None)
        if det.colour_rgb is not None:
            t.rgbs.append((*(float(v) for v in det.colour_rgb), w))
        if det.colour_label is not None:
            t.colour_votes[det.colour_label] = t.colour_votes.get(det.colour_label, 0.0) + w
        if det.identity is not None:
            s = det.identity_score if det.identity_score is not None else 1.0
            t.identity_votes[det.identity] = t.identity_votes.get(det.identity, 0.0) + w * max(float(s), 1e-3)
        t.frames.add((round(float(det.stamp), 6), int(det.frame_seq)))
        t.first_seen = min(t.first_seen, float(det.stamp))
        t.last_seen = max(t.last_seen, float(det.stamp))
        if det.image is not None and w > t.best_quality:
            t.best_quality = w
            t.image = det.image
        if len(t.positions) > tp.max_samples:  # drop the lowest-weight sample
            k = int(np.argmin(t.weights))
            del t.positions[k], t.weights[k], t.approaches[k]
        self._estimate(t, tp)

    def _estimate(self, t: _Track, tp: TypeParams) -> None:
        p = np.asarray(t.positions)
        w = np.asarray(t.weights)
        med = np.array([weighted_median(p[:, k], w) for k in range(3)])
        keep = np.hypot(p[:, 0] - med[0], p[:, 1] - med[1]) <= tp.outlier_distance
        if not keep.any():
            keep[:] = True
        wk = w[keep]
        mean = (p[keep] * wk[:, None]).sum(axis=0) / wk.sum()
        t.position = mean
        t.counted = keep
        t.version += 1  # every change of a track ends in an estimate
        t.spread = float(np.sqrt((wk * ((p[keep] - mean) ** 2).sum(axis=1)).sum() / wk.sum()))

    def _merge_duplicates(self, t: _Track, tp: TypeParams) -> _Track:
        for o in list(self._tracks):
            if o is t or o.type != t.type or o.position is None or not any(o is x for x in self._tracks):
                continue  # (a track dropped earlier in this loop is gone)
            if float(np.hypot(*(o.position[:2] - t.position[:2]))) >= tp.merge_distance:
                continue
            if t.type == "face":
                a, b = t.identity(), o.identity()
                if a not in (None, UNKNOWN) and b not in (None, UNKNOWN) and a != b:
                    continue
            keep, drop = (t, o) if (t.confirmed, t.count, -t.id) >= (o.confirmed, o.count, -o.id) else (o, t)
            keep.positions += drop.positions
            keep.weights += drop.weights
            keep.approaches += drop.approaches
            keep.rgbs += drop.rgbs
            for src, dst in ((drop.colour_votes, keep.colour_votes), (drop.identity_votes, keep.identity_votes)):
                for k, v in src.items():
                    dst[k] = dst.get(k, 0.0) + v
            keep.frames |= drop.frames
            keep.first_seen = min(keep.first_seen, drop.first_seen)
            keep.last_seen = max(keep.last_seen, drop.last_seen)
            keep.confirmed = keep.confirmed or drop.confirmed
            keep.version += 1
            if drop.best_quality > keep.best_quality:
                keep.best_quality, keep.image = drop.best_quality, drop.image
            self._tracks.remove(drop)
            self._estimate(keep, tp)
            t = keep
        return t

    def _snapshot(self, t: _Track) -> TrackedObject:
        """The track's snapshot, rebuilt only when the track changed since the last one (snapshots
        are frozen; their vote dicts are copies that callers must not mutate)."""
        if t.snap is not None and t.snap[0] == t.version:
            return t.snap[1]
        snap = self._build_snapshot(t)
        t.snap = (t.version, snap)
        return snap

    def _build_snapshot(self, t: _Track) -> TrackedObject:
        approach = None
        # the approach poses of the samples that count in the position (outliers left out)
        rows = [(*a, w) for a, w, k in zip(t.approaches, t.weights, t.counted) if a is not None and k]
        if not rows:
            rows = [(*a, w) for a, w in zip(t.approaches, t.weights) if a is not None]
        if rows:
            a = np.asarray(rows)
            w = a[:, 3]
            mx, my = float((a[:, 0] * w).sum() / w.sum()), float((a[:, 1] * w).sum() / w.sum())
            approach = (mx, my, circular_mean(a[:, 2], w))
        rgb = None
        if t.rgbs:
            c = np.asarray(t.rgbs)
            rgb = tuple(float(v) for v in (c[:, :3] * c[:, 3:]).sum(axis=0) / c[:, 3].sum())
        return TrackedObject(
            id=t.id, type=t.type, count=t.count, confirmed=t.confirmed,
            position=tuple(float(v) for v in t.position), approach=approach,
            colour=_vote(t.colour_votes), colour_votes=dict(t.colour_votes),
            identity=t.identity(), identity_votes=dict(t.identity_votes), image=t.image,
            spread=t.spread, first_seen=t.first_seen, last_seen=t.last_seen, colour_rgb=rgb)
