"""A particle filter for 2D localization on a static occupancy map (AMCL-like).

- Motion: the odometry motion model (Thrun, Burgard, Fox, *Probabilistic Robotics*, table 5.6;
  AMCL's ``diff`` model), with noise parameters ``alpha1..alpha4``.
- Measurement: the likelihood-field laser model: each beam end point is scored by the distance to
  the nearest occupied cell, ``p = z_hit * exp(-d^2 / (2 sigma_hit^2)) + z_rand / range_max``;
  readings outside the laser's limits (max-range, ``-inf`` below range_min, NaN) are skipped; a
  particle's weight is multiplied by ``sum(p^3)`` over the beams, as AMCL does (a robust, tempered
  combination of the beams).
- Resampling: low-variance (systematic) resampling, with an adaptive particle count from KLD
  sampling (Fox 2003) between ``min_particles`` and ``max_particles``.
- Recovery: augmented MCL (``alpha_slow``, ``alpha_fast``): when the recent measurement
  likelihood drops below the long-term average, a fraction of the particles is drawn uniformly
  from free space, so a wrong initial guess or a kidnapping is recovered from.

- Lost localization (``navigation.lost``): when the scans stop agreeing with the map,
  :meth:`ParticleFilter.start_recovery` spreads the particles (around the estimate and over the
  whole free space) with augmented MCL on.

All poses ``(x, y, yaw)`` in the map frame (m, rad). The scan's beams are given in the laser frame,
which sits at ``mount_xy`` in the base frame facing forward. Randomness only from the passed
``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from navigation.grid import OccupancyGrid


@dataclass(frozen=True)
class ParticleFilterParams:
    """Parameters; the defaults are AMCL's where AMCL has one, tuned for our simulated base."""

    min_particles: int = 500
    max_particles: int = 5000
    alpha1: float = 0.02  # rotation noise from rotation
    alpha2: float = 0.01  # rotation noise from translation
    alpha3: float = 0.02  # translation noise from translation
    alpha4: float = 0.01  # translation noise from rotation
    z_hit: float = 0.95
    z_rand: float = 0.05
    sigma_hit: float = 0.03  # m
    likelihood_max_dist: float = 2.0  # m; distances beyond are clamped
    max_beams: int = 60
    beam_temper: float = 4.0  # log-likelihoods of the beams are summed and divided by this
    update_min_d: float = 0.05  # m of motion before a measurement update
    update_min_a: float = math.radians(5)  # rad of turn before a measurement update
    resample_interval: int = 1
    kld_err: float = 0.01
    kld_z: float = 2.326  # upper 0.99 quantile of the standard normal
    kld_bin_xy: float = 0.25  # m
    kld_bin_yaw: float = math.radians(10)
    alpha_slow: float = 0.001
    alpha_fast: float = 0.1
    init_sigma_xy: float = 0.5  # m, spread of the initial cloud around the guess
    init_sigma_yaw: float = math.radians(25)


class LikelihoodField:
    """Per-cell measurement likelihood of a beam ending in that cell (precomputed).

    The distance to the nearest obstacle is computed on the map upsampled ``upsample`` times
    (nearest neighbour), measured to the obstacle cells' boundaries, so a beam ending on a wall's
    surface scores as a hit instead of half a cell off.

    Args:
        grid: the static map; occupied cells are the obstacles, unknown cells count as far from
            everything (they score ``z_rand / range_max``).
        sigma_hit, z_hit, z_rand, max_dist: the model parameters (m).
        range_max: the laser's maximum range (m).
        upsample: sub-cells per cell edge (reduced for big maps to keep the field <= 4 M cells).
    """

    def __init__(self, grid: OccupancyGrid, *, sigma_hit: float, z_hit: float, z_rand: float,
                 max_dist: float, range_max: float, upsample: int = 4):
        self.grid = grid
        k = max(1, int(upsample))
        while k > 1 and grid.rows * grid.cols * k * k > 4_000_000:
            k -= 1
        self.upsample = k
        occ = np.kron(grid.occupied, np.ones((k, k), dtype=bool)) if k > 1 else grid.occupied
        unknown = np.kron(grid.unknown, np.ones((k, k), dtype=bool)) if k > 1 else grid.unknown
        res = grid.resolution / k
        if occ.any():
            # distance from a sub-cell centre to the nearest occupied sub-cell's boundary
            dist = np.maximum(ndimage.distance_transform_edt(~occ) - 0.5, 0.0) * res
        else:
            dist = np.full(occ.shape, max_dist)
        dist = np.minimum(dist, max_dist)
        self.distance = dist
        p = z_hit * np.exp(-(dist ** 2) / (2.0 * sigma_hit ** 2)) + z_rand / range_max
        p[unknown] = z_rand / range_max
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.resolution = res
        self.outside = float(z_rand / range_max)


@njit(cache=True)
def beam_weights(px, py, pth, ranges, angles, mount_x, mount_y, ox, oy, cos_o, sin_o, res, rows, cols, field,
             outside):  # pragma: no cover - compiled
    n = px.shape[0]
    m = ranges.shape[0]
    # beam end points in the laser frame
    bx = np.empty(m)
    by = np.empty(m)
    for k in range(m):
        bx[k] = ranges[k] * math.cos(angles[k]) + mount_x
        by[k] = ranges[k] * math.sin(angles[k]) + mount_y
    out = np.empty(n)
    for i in range(n):
        c = math.cos(pth[i])
        s = math.sin(pth[i])
        x0 = px[i] - ox
        y0 = py[i] - oy
        total = 0.0
        for k in range(m):
            ex = x0 + c * bx[k] - s * by[k]
            ey = y0 + s * bx[k] + c * by[k]
            gx = cos_o * ex + sin_o * ey
            gy = -sin_o * ex + cos_o * ey
            col = int(math.floor(gx / res))
            row = rows - 1 - int(math.floor(gy / res))
            if row < 0 or row >= rows or col < 0 or col >= cols:
                pz = outside
            else:
                pz = field[row, col]
            total += math.log(pz)
        out[i] = total
    return out


#: odometry changes smaller than these (m, rad) wait until they add up before particles move: a
#: standing base's settling would otherwise move them (and re-do the estimate) every tick
MIN_PREDICT_D = 1e-4
MIN_PREDICT_A = 1e-4


def _angle_diff(a, b):
    d = np.asarray(a) - np.asarray(b)
    return (d + np.pi) % (2 * np.pi) - np.pi


class ParticleFilter:
    """Monte Carlo localization on a static map.

    Args:
        grid: the static map.
        rng: the random generator (all randomness comes from it).
        params: filter parameters.
        range_max: the laser's maximum range (m), for the random-measurement term.
    """

    def __init__(self, grid: OccupancyGrid, rng: np.random.Generator, params: ParticleFilterParams | None = None,
                 *, range_max: float = 8.0):
        self.grid = grid
        self.rng = rng
        self.params = params or ParticleFilterParams()
        p = self.params
        self.field = LikelihoodField(grid, sigma_hit=p.sigma_hit, z_hit=p.z_hit, z_rand=p.z_rand,
                                     max_dist=p.likelihood_max_dist, range_max=range_max)
        fr, fc = np.nonzero(grid.free)
        self._free_cells = (fr, fc)
        self._cache: dict = {}  # the estimates, until the particles or weights change
        self.particles = np.zeros((0, 3))
        self.weights = np.zeros(0)
        self._odom_ref: np.ndarray | None = None  # odometry pose at the last measurement update
        self._odom_last: np.ndarray | None = None
        self._w_slow = 0.0
        self._w_fast = 0.0
        self._updates = 0
        self.updates = 0  # measurement updates done
        #: augmented-MCL recovery (random particles when the likelihood drops). On for the first
        #: localization; a converged robot among unmapped obstacles (wells) is better without it,
        #: since their beams lower the likelihood and random particles could take over.
        self.recovery = True

    # ------------------------------------------------------------------ state
    @property
    def particles(self) -> np.ndarray:
        """(n, 3) x, y, yaw. Assigning it (or ``weights``) is a change; so is every method that
        moves them; an outside in-place edit must call ``changed()``."""
        return self._particles

    @particles.setter
    def particles(self, value) -> None:
        self._particles = value
        self.changed()

    @property
    def weights(self) -> np.ndarray:
        return self._weights

    @weights.setter
    def weights(self, value) -> None:
        self._weights = value
        self.changed()

    def changed(self) -> None:
        """The particles or weights changed: estimates are computed afresh."""
        self._cache.clear()

    # ------------------------------------------------------------------ initialisation
    def initialise(self, pose, *, sigma_xy: float | None = None, sigma_yaw: float | None = None,
                   n: int | None = None) -> None:
        """A Gaussian cloud around ``pose`` (x, y, yaw); particles in non-free cells are redrawn."""
        p = self.params
        sx = p.init_sigma_xy if sigma_xy is None else sigma_xy
        sy = p.init_sigma_yaw if sigma_yaw is None else sigma_yaw
        n = n or p.max_particles
        pts = np.empty((0, 3))
        for _ in range(20):
            m = n - len(pts)
            cand = np.column_stack([self.rng.normal(pose[0], sx, m), self.rng.normal(pose[1], sx, m),
                                    self.rng.normal(pose[2], sy, m)])
            pts = np.vstack([pts, cand[self._in_free(cand)]])
            if len(pts) >= n:
                break
        if len(pts) < n:  # the guess is hopeless (deep in a wall): fall back to the whole map
            pts = np.vstack([pts, self._uniform(n - len(pts))])
        pts[:, 2] = _angle_diff(pts[:, 2], 0.0)
        self.particles = pts[:n]
        self.weights = np.full(n, 1.0 / n)
        self._w_slow = self._w_fast = 0.0

    def initialise_global(self, n: int | None = None) -> None:
        """Particles uniform over the free space (global localization)."""
        n = n or self.params.max_particles
        self.particles = self._uniform(n)
        self.weights = np.full(n, 1.0 / n)

    def start_recovery(self, pose, *, sigma_xy: float = 1.0, sigma_yaw: float = math.radians(60),
                       global_fraction: float = 0.5, n: int | None = None) -> None:
        """Lost (kidnapped): spread ``max_particles`` particles, ``global_fraction`` of them
        uniform over the free space and the rest a wide Gaussian cloud around ``pose`` (the last
        belief), and turn the augmented-MCL recovery on. The long-term likelihood average is kept,
        so random particles keep coming while the scans score below what a localized robot saw."""
        n = n or self.params.max_particles
        k = int(round(global_fraction * n))
        w_slow, w_fast = self._w_slow, self._w_fast
        self.initialise(pose, sigma_xy=sigma_xy, sigma_yaw=sigma_yaw, n=n)
        if k > 0:
            self.particles[:k] = self._uniform(k)
            self.changed()
        self._w_slow, self._w_fast = w_slow, w_fast
        self.recovery = True

    def _in_free(self, pts: np.ndarray) -> np.ndarray:
        r, c = self.grid.world_to_cell(pts[:, 0], pts[:, 1])
        ok = self.grid.in_bounds(r, c)
        out = np.zeros(len(pts), dtype=bool)
        out[ok] = self.grid.free[r[ok], c[ok]]
        return out

    def _uniform(self, n: int) -> np.ndarray:
        fr, fc = self._free_cells
        if len(fr) == 0 or n <= 0:
            return np.zeros((max(n, 0), 3))
        idx = self.rng.integers(0, len(fr), n)
        jitter = self.rng.random((n, 2))
        x, y = self.grid.grid_to_world_continuous(fr[idx] + jitter[:, 0], fc[idx] + jitter[:, 1])
        return np.column_stack([x, y, self.rng.uniform(-np.pi, np.pi, n)])

    # ------------------------------------------------------------------ motion
    def predict(self, odom_pose) -> None:
        """Move the particles by the odometry change since the last call (odometry motion model)."""
        odom = np.array(odom_pose, dtype=float)  # a copy: the caller may change its array in place
        if self._odom_last is None:
            self._odom_last = odom
            self._odom_ref = odom
            return
        x0, y0, t0 = self._odom_last
        x1, y1, t1 = odom
        dx, dy = x1 - x0, y1 - y0
        trans = math.hypot(dx, dy)
        if trans < MIN_PREDICT_D and abs(float(_angle_diff(t1, t0))) < MIN_PREDICT_A:
            return  # a standing robot's odometry creeps by micrometres: kept until it adds up
        self._odom_last = odom
        if trans < 0.01:
            # a short step: its direction is noise, so no first rotation, and the translation is
            # the signed step along the heading (unsigned, creeping backwards at 8 mm per update
            # moved the particles forwards: the estimate left the robot 30 cm behind)
            rot1 = 0.0
            trans = dx * math.cos(t0) + dy * math.sin(t0)
        else:
            rot1 = float(_angle_diff(math.atan2(dy, dx), t0))
        rot2 = float(_angle_diff(_angle_diff(t1, t0), rot1))
        if trans == 0.0 and rot2 == 0.0 and rot1 == 0.0:
            return
        # AMCL: treat driving backwards as forward with the smaller rotation
        r1n = min(abs(rot1), abs(_angle_diff(rot1, math.pi)))
        r2n = min(abs(rot2), abs(_angle_diff(rot2, math.pi)))
        p = self.params
        n = len(self.particles)
        rng = self.rng
        s_r1 = math.sqrt(p.alpha1 * r1n ** 2 + p.alpha2 * trans ** 2)
        s_tr = math.sqrt(p.alpha3 * trans ** 2 + p.alpha4 * (r1n ** 2 + r2n ** 2))
        s_r2 = math.sqrt(p.alpha1 * r2n ** 2 + p.alpha2 * trans ** 2)
        r1h = rot1 - (rng.normal(0.0, s_r1, n) if s_r1 > 0 else 0.0)
        trh = trans - (rng.normal(0.0, s_tr, n) if s_tr > 0 else 0.0)
        r2h = rot2 - (rng.normal(0.0, s_r2, n) if s_r2 > 0 else 0.0)
        th = self.particles[:, 2]
        self.particles[:, 0] += trh * np.cos(th + r1h)
        self.particles[:, 1] += trh * np.sin(th + r1h)
        self.particles[:, 2] = _angle_diff(th + r1h + r2h, 0.0)
        self.changed()

    def moved_enough(self) -> bool:
        """True when the odometry moved beyond update_min_d / update_min_a since the last update."""
        if self._odom_ref is None or self._odom_last is None:
            return True
        d = np.hypot(*(self._odom_last[:2] - self._odom_ref[:2]))
        a = abs(float(_angle_diff(self._odom_last[2], self._odom_ref[2])))
        return d >= self.params.update_min_d or a >= self.params.update_min_a

    # ------------------------------------------------------------------ measurement
    def update_scan(self, scan, *, force: bool = False) -> bool:
        """``update`` with a ``robot_api.messages.LaserScan`` (its ranges, angles, limits, mount)."""
        return self.update(scan.ranges, scan.angles, range_max=scan.range_max, range_min=scan.range_min,
                           mount_xy=scan.mount_xy, force=force)

    def update(self, ranges, angles, *, range_max: float, mount_xy=(0.0, 0.0), range_min: float = 0.0,
               force: bool = False) -> bool:
        """Weight the particles by a scan, then resample. Returns False if skipped (no motion)."""
        if not force and self.updates > 0 and not self.moved_enough():
            return False
        p = self.params
        r = np.asarray(ranges, dtype=float)
        a = np.asarray(angles, dtype=float)
        step = max(1, int(math.ceil(len(r) / p.max_beams)))
        r, a = r[::step], a[::step]
        ok = np.isfinite(r) & (r < range_max) & (r > range_min)
        r, a = r[ok], a[ok]
        if len(r) == 0:
            return False
        g = self.grid
        ox, oy, oyaw = g.origin
        w = beam_weights(self.particles[:, 0].copy(), self.particles[:, 1].copy(), self.particles[:, 2].copy(),
                     np.ascontiguousarray(r), np.ascontiguousarray(a), float(mount_xy[0]), float(mount_xy[1]),
                     ox, oy, math.cos(oyaw), math.sin(oyaw), self.field.resolution, self.field.p.shape[0],
                     self.field.p.shape[1], self.field.p, self.field.outside)
        loglik = w / p.beam_temper
        # per-beam geometric-mean likelihood, averaged over particles: comparable across scans
        w_avg = float(np.mean(np.exp(w / len(r))))
        w = self.weights * np.exp(loglik - loglik.max())
        total = w.sum()
        if not np.isfinite(total) or total <= 0:
            w = np.full(len(w), 1.0 / len(w))
        else:
            w = w / total
        self.weights = w
        if self._w_slow == 0.0:
            self._w_slow = self._w_fast = w_avg
        else:
            self._w_slow += p.alpha_slow * (w_avg - self._w_slow)
            self._w_fast += p.alpha_fast * (w_avg - self._w_fast)
        self._odom_ref = self._odom_last
        self.updates += 1
        if self.updates % p.resample_interval == 0:
            self.resample()
        return True

    # ------------------------------------------------------------------ resampling
    def _kld_count(self, pts: np.ndarray) -> int:
        p = self.params
        bx = np.floor(pts[:, 0] / p.kld_bin_xy).astype(np.int64)
        by = np.floor(pts[:, 1] / p.kld_bin_xy).astype(np.int64)
        bt = np.floor(pts[:, 2] / p.kld_bin_yaw).astype(np.int64)
        # one int64 per bin (a 1-D unique is much faster than unique rows)
        k = len(np.unique((bx & 0x1FFFFF) << 42 | (by & 0x1FFFFF) << 21 | (bt & 0x1FFFFF)))
        if k <= 1:
            return p.min_particles
        b = 2.0 / (9.0 * (k - 1))
        n = (k - 1) / (2.0 * p.kld_err) * (1.0 - b + math.sqrt(b) * p.kld_z) ** 3
        return int(min(max(math.ceil(n), p.min_particles), p.max_particles))

    def resample(self) -> None:
        """Low-variance resampling to a KLD-adapted count, with random particles for recovery."""
        p = self.params
        rng = self.rng
        w = self.weights
        cum = np.cumsum(w)
        cum[-1] = 1.0
        m = p.max_particles
        idx = np.searchsorted(cum, (rng.random() + np.arange(m)) / m)
        drawn = self.particles[idx]
        n = self._kld_count(drawn)
        idx = np.searchsorted(cum, (rng.random() + np.arange(n)) / n)
        new = self.particles[idx].copy()
        weights = np.ones(n)
        if self.recovery and self._w_slow > 0:
            frac = max(0.0, 1.0 - self._w_fast / self._w_slow)
            k = int(round(frac * n))
            if k > 0:
                pick = rng.choice(n, k, replace=False)
                new[pick] = self._uniform(k)
                # random newcomers start nearly weightless: they take over only if the next scans
                # prefer them (a lost filter), and never bias the estimate before that
                weights[pick] = 1e-3
        self.particles = new
        self.weights = weights / weights.sum()

    # ------------------------------------------------------------------ estimates
    def _core(self, iterations: int = 3, gate_xy: float = 0.5, gate_yaw: float = math.radians(30)):
        """Weights restricted to the main mode: the weighted mean, re-taken over the particles
        within the gates around it (stray and newly injected particles do not drag it). Cached
        until the particles change (the tree asks for the estimate and spread several times a
        tick, and a standing robot's particles do not move)."""
        key = ("core", iterations, gate_xy, gate_yaw)
        if key not in self._cache:
            self._cache[key] = self._core_of(iterations, gate_xy, gate_yaw)
        return self._cache[key]

    def _core_of(self, iterations: int, gate_xy: float, gate_yaw: float):
        w = self.weights.copy()
        pts = self.particles
        for _ in range(iterations):
            tot = w.sum()
            if tot <= 0:
                break
            x = float(np.sum(w * pts[:, 0]) / tot)
            y = float(np.sum(w * pts[:, 1]) / tot)
            yaw = math.atan2(float(np.sum(w * np.sin(pts[:, 2]))), float(np.sum(w * np.cos(pts[:, 2]))))
            near = (np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= gate_xy) & (np.abs(_angle_diff(pts[:, 2], yaw)) <= gate_yaw)
            if not near.any():
                break
            w = np.where(near, self.weights, 0.0)
        tot = w.sum()
        return w / tot if tot > 0 else self.weights

    def estimate(self) -> tuple[float, float, float]:
        """Pose of the main mode: weighted mean (circular for yaw) of its particles."""
        if "estimate" not in self._cache:
            self._cache["estimate"] = self._estimate()
        return self._cache["estimate"]

    def _estimate(self) -> tuple[float, float, float]:
        w = self._core()
        x = float(np.sum(w * self.particles[:, 0]))
        y = float(np.sum(w * self.particles[:, 1]))
        yaw = math.atan2(float(np.sum(w * np.sin(self.particles[:, 2]))), float(np.sum(w * np.cos(self.particles[:, 2]))))
        return (x, y, yaw)

    def spread(self) -> tuple[float, float, float]:
        """Spread of the main mode and how much of the belief it holds: (sqrt of the trace of
        its xy covariance in m, its yaw circular standard deviation in rad, its weight 0..1).
        Small spreads with a weight near 1 mean converged."""
        if "spread" not in self._cache:
            self._cache["spread"] = self._spread()
        return self._cache["spread"]

    def _spread(self) -> tuple[float, float, float]:
        core = self._core()
        pts = self.particles
        x = float(np.sum(core * pts[:, 0]))
        y = float(np.sum(core * pts[:, 1]))
        var = float(np.sum(core * ((pts[:, 0] - x) ** 2 + (pts[:, 1] - y) ** 2)))
        rbar = math.hypot(float(np.sum(core * np.sin(pts[:, 2]))), float(np.sum(core * np.cos(pts[:, 2]))))
        yaw_std = math.sqrt(max(-2.0 * math.log(max(rbar, 1e-12)), 0.0))
        mass = float(self.weights[core > 0].sum())
        return math.sqrt(var), yaw_std, mass

    def converged(self, *, xy: float = 0.05, yaw: float = math.radians(3), mass: float = 0.9) -> bool:
        """True when the main mode is tight (``xy`` m, ``yaw`` rad) and holds ``mass`` of the belief."""
        s_xy, s_yaw, m = self.spread()
        return s_xy <= xy and s_yaw <= yaw and m >= mass
