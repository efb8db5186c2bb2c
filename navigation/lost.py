"""Is the robot lost? One scan scored against the map from the pose estimate, and a detector
that fires when the scans keep disagreeing (kidnapped, or the particle filter lost track).

- :func:`scan_match` scores how well one scan agrees with the map from a pose: the fraction of
  beams ending on a mapped wall, and of beams that passed through one;
- :class:`LostDetector` fires when that agreement stays low for a few consecutive scans; then
  :meth:`navigation.localization.ParticleFilter.start_recovery` spreads the particles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from navigation.localization import LikelihoodField


@njit(cache=True)
def _scan_match(x, y, yaw, ranges, angles, mount_x, mount_y, ox, oy, cos_o, sin_o, fres, distance, match_dist,
                res, occupied, through_margin):  # pragma: no cover - compiled
    frows, fcols = distance.shape
    rows, cols = occupied.shape
    c = math.cos(yaw)
    s = math.sin(yaw)
    lx = x + c * mount_x - s * mount_y - ox
    ly = y + s * mount_x + c * mount_y - oy
    ux = cos_o * lx + sin_o * ly  # laser position in local grid metres
    uy = -sin_o * lx + cos_o * ly
    agree = 0
    through = 0
    step = 0.5 * res
    for k in range(ranges.shape[0]):
        a = yaw + angles[k]
        dx = math.cos(a)
        dy = math.sin(a)
        ddx = cos_o * dx + sin_o * dy
        ddy = -sin_o * dx + cos_o * dy
        r = ranges[k]
        ex = ux + r * ddx
        ey = uy + r * ddy
        col = int(math.floor(ex / fres))
        row = frows - 1 - int(math.floor(ey / fres))
        if 0 <= row < frows and 0 <= col < fcols and distance[row, col] <= match_dist:
            agree += 1
            continue
        # not on a wall: did the beam cross a mapped wall before its end (impossible from the true pose)?
        n = int((r - through_margin) / step)
        for i in range(1, n + 1):
            t = i * step
            cc = int(math.floor((ux + t * ddx) / res))
            rr = rows - 1 - int(math.floor((uy + t * ddy) / res))
            if rr < 0 or rr >= rows or cc < 0 or cc >= cols:
                break
            if occupied[rr, cc]:
                through += 1
                break
    return agree, through


@dataclass(frozen=True)
class ScanMatch:
    """How one scan agrees with the map from a pose.

    Attributes:
        beams: beams scored (finite, between the laser's range limits).
        agree: beams whose end point lies within ``match_dist`` of a mapped wall (their range is the
            map's, up to the pose error and the noise).
        through: beams that ended elsewhere after crossing a mapped wall (by more than the margin):
            from the true pose a beam never passes through a wall, while an unmapped obstacle (a
            well, a box) only makes beams shorter.
    """

    beams: int
    agree: int
    through: int

    @property
    def agree_fraction(self) -> float:
        return self.agree / self.beams if self.beams else 1.0

    @property
    def through_fraction(self) -> float:
        return self.through / self.beams if self.beams else 0.0


def scan_match(field: LikelihoodField, occupied: np.ndarray, pose, ranges, angles, *, range_min: float,
               range_max: float, mount_xy=(0.0, 0.0), match_dist: float = 0.10, through_margin: float = 0.15,
               max_beams: int = 180) -> ScanMatch:
    """Score one scan against the map from ``pose`` (x, y, yaw) in the map frame.

    Args:
        field: the likelihood field (its ``distance`` to the nearest wall, m, per sub-cell).
        occupied: the static map's occupied cells (the grid ``field`` was built from).
        pose: the robot's pose (map frame, m, rad).
        ranges, angles: the scan (m; rad in the laser frame); max-range and out-of-limit readings
            are left out.
        range_min, range_max: the laser's limits (m).
        mount_xy: the laser's position in the base frame (m).
        match_dist: an end point this close to a wall (m) agrees with the map.
        through_margin: the last part of a beam (m) not checked for crossing walls (a beam that
            grazes the wall it ends on).
        max_beams: at most this many beams, evenly spaced, are scored.
    """
    g = field.grid
    r = np.asarray(ranges, dtype=float)
    a = np.asarray(angles, dtype=float)
    step = max(1, int(math.ceil(len(r) / max_beams)))
    r, a = r[::step], a[::step]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & (r < range_max) & (r > range_min)
    r, a = np.ascontiguousarray(r[ok]), np.ascontiguousarray(a[ok])
    if len(r) == 0:
        return ScanMatch(0, 0, 0)
    ox, oy, oyaw = g.origin
    agree, through = _scan_match(float(pose[0]), float(pose[1]), float(pose[2]), r, a, float(mount_xy[0]),
                                 float(mount_xy[1]), ox, oy, math.cos(oyaw), math.sin(oyaw), field.resolution,
                                 field.distance, match_dist, g.resolution, occupied, through_margin)
    return ScanMatch(len(r), int(agree), int(through))


@dataclass(frozen=True)
class LostParams:
    """When the scans stop matching the map (see :func:`scan_match`).

    The detector fires when ``scans`` consecutive scans each have an agreement fraction below
    ``min_agree``. Measured on the default world (180 beams scored per scan, 10 Hz): a whole
    nominal mission agrees 0.95 (median) and 0.84 at worst with the default noise, 0.95 and 0.81
    at worst with the harsh noise (best of 5 consecutive scans at worst: 0.85 and 0.83; the
    unmapped wells hide 5-15 % of the beams); at most 1.7 % of beams pass through walls. Kidnapped
    in the simulator by 1 m and 60 degrees the agreement falls to 0.05 (29 % through walls), by
    0.3 m and 15 degrees to 0.27; synthetic kidnaps in a small room stay below 0.3. The
    threshold 0.5 leaves 0.3 below the worst nominal scan; 5 scans (0.5 s) ride out a single bad
    one.
    """

    min_agree: float = 0.5
    scans: int = 5
    match_dist: float = 0.10  # m
    through_margin: float = 0.15  # m
    max_beams: int = 180

    def __post_init__(self) -> None:
        if not 0.0 < self.min_agree < 1.0:
            raise ValueError(f"min_agree: expected a fraction in (0, 1), got {self.min_agree!r}")
        if not self.scans >= 1:
            raise ValueError(f"scans: expected >= 1, got {self.scans!r}")


class LostDetector:
    """Watches the scans of a localized robot; fires once they stop matching the map.

    Args:
        field: the likelihood field of the static map.
        occupied: the static map's occupied cells.
        params: thresholds.
    """

    def __init__(self, field: LikelihoodField, occupied: np.ndarray, params: LostParams | None = None):
        self.field = field
        self.occupied = np.ascontiguousarray(occupied, dtype=np.bool_)
        self.params = params or LostParams()
        self.window: list[ScanMatch] = []  # the current run of low-agreement scans
        self.last: ScanMatch | None = None
        self.nominal: float | None = None  # running mean agreement of the matching scans

    def reset(self) -> None:
        self.window = []

    def score(self, pose, ranges, angles, *, range_min: float, range_max: float, mount_xy=(0.0, 0.0)) -> ScanMatch:
        p = self.params
        return scan_match(self.field, self.occupied, pose, ranges, angles, range_min=range_min, range_max=range_max,
                          mount_xy=mount_xy, match_dist=p.match_dist, through_margin=p.through_margin,
                          max_beams=p.max_beams)

    def update(self, match: ScanMatch) -> bool:
        """Add one scan's score; True when the last ``scans`` scans all agreed less than ``min_agree``."""
        self.last = match
        if match.beams == 0:
            return False  # nothing in sight: no evidence either way
        if match.agree_fraction >= self.params.min_agree:
            self.window = []
            f = match.agree_fraction
            self.nominal = f if self.nominal is None else self.nominal + 0.05 * (f - self.nominal)
            return False
        self.window.append(match)
        return len(self.window) >= self.params.scans

    def trigger(self) -> str:
        """What dropped, by how much (for the recovery record)."""
        w = self.window[-self.params.scans:]
        if not w:
            return "scan agrees with the map"
        agree = [m.agree_fraction for m in w]
        through = [m.through_fraction for m in w]
        before = f"from {self.nominal:.0%} " if self.nominal is not None else ""
        return (f"scan-to-map agreement fell {before}to {min(agree):.0%}-{max(agree):.0%} of beams (threshold "
                f"{self.params.min_agree:.0%}) for {len(w)} scans, {max(through):.0%} through mapped walls")
