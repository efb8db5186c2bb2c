"""Laser faults (``GROUPS['laser']``): scan_drop, scan_spurious, scan_blackout."""

from __future__ import annotations

import math

import numpy as np


class LaserFaults:
    """The laser faults, applied to each scan's ranges.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def scan(self, robot, t: float, ranges: np.ndarray) -> np.ndarray:
        """Ranges of one scan (float64, +inf = no return, -inf = below range_min) after the nominal
        noise."""
        sc = robot._cfg.scan
        n = len(ranges)
        out = ranges
        if "scan_spurious" in self.s:
            rng = self.s["scan_spurious"].rng
            u, v = rng.random(n), rng.random(n)
            hit = u < 0.06 * self._i("scan_spurious", t)
            if hit.any():
                out = out.copy()
                # up to the true range (a reading below range_min: range_min), 2 m at most
                top = np.minimum(np.where(np.isfinite(out), out, np.where(np.isneginf(out), sc.range_min, 2.0)), 2.0)
                out[hit] = sc.range_min + v[hit] * np.maximum(top[hit] - sc.range_min, 0.0)
                self.inject(t, "scan_spurious", f"{int(hit.sum())} false short returns")
        if "scan_drop" in self.s:
            rng = self.s["scan_drop"].rng
            u, v = rng.random(n), rng.random(n)
            lost = u < 0.3 * self._i("scan_drop", t)
            if lost.any():
                out = out.copy()
                nan = lost & (v < 0.5)
                out[lost & ~nan] = np.inf
                out[nan] = np.nan
                self.inject(t, "scan_drop", f"{int(lost.sum())} beams lost ({int(nan.sum())} NaN)")
        if "scan_blackout" in self.s and self._i("scan_blackout", t) > 0:
            st = self.s["scan_blackout"]
            ang = robot._scan_angles
            off = np.abs(np.remainder(ang - st.extra["centre"] + math.pi, 2 * math.pi) - math.pi)
            blind = off <= st.extra["half_width"]
            if blind.any():
                out = out.copy()
                out[blind] = np.inf
        return out
