"""The fault injector: applies a parsed ``FaultPlan`` (``sim/faults/spec.py``) to a running simulation.

``FaultInjector`` holds each fault's state and stream, calls the faults of every physics step, keeps the
log, and knows the free places (kidnap and blocked_path put things there). The faults themselves are
in one module per group of ``GROUPS`` (camera, laser, base, world, arm, people), by what they act on.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sim.faults.arm import ArmFaults
from sim.faults.base import BaseFaults
from sim.faults.camera import CameraFaults
from sim.faults.laser import LaserFaults
from sim.faults.people import PeopleFaults
from sim.faults.spec import Fault, FaultPlan, fault_rng
from sim.faults.world import Box, WorldFaults

KIDNAP_OPEN_WINDOW = 300.0  # s: an open-ended kidnap window draws its time from its first 300 s


@dataclass
class _Episodes:
    """A Poisson process of episodes inside a fault's window, drawn lazily in time order from the
    fault's own stream (the draws depend on nothing but the stream and the clock)."""

    fault: Fault
    rng: np.random.Generator
    rate: float  # episodes per second
    lo: float  # duration bounds (s)
    hi: float
    next_start: float = math.nan
    current: tuple[float, float] | None = None

    def __post_init__(self):
        self.next_start = self._gap(self.fault.start)

    def _gap(self, after: float) -> float:
        if self.rate <= 0:
            return math.inf
        return after + float(self.rng.exponential(1.0 / self.rate))

    def update(self, t: float) -> tuple[float, float] | None:
        """Advance to time ``t``; returns a newly started episode (start, end), else None."""
        if self.current is not None and t >= self.current[1]:
            self.current = None
        if self.current is None and t >= self.next_start and self.next_start < self.fault.end:
            t0 = self.next_start
            t1 = min(t0 + float(self.rng.uniform(self.lo, self.hi)), self.fault.end)
            self.current = (t0, t1)
            self.next_start = self._gap(t1)
            return self.current
        return None

    def on(self, t: float) -> bool:
        return self.current is not None and self.current[0] <= t < self.current[1]


@dataclass
class _State:
    """Per-fault mutable state."""

    fault: Fault
    rng: np.random.Generator
    on: bool = False  # for window faults: logged as started
    extra: dict = field(default_factory=dict)


class FaultInjector(CameraFaults, LaserFaults, BaseFaults, WorldFaults, ArmFaults, PeopleFaults):
    """Applies a ``FaultPlan`` to a running simulation through the hooks in ``sim.robot`` and
    ``sim.simulator``. Logs every injection as ``(sim time, name, detail)``. The faults of each
    group come from its base class (``CameraFaults`` in ``sim/faults/camera.py``, and so on)."""

    def __init__(self, plan: FaultPlan, sim):
        self.plan = plan
        self.sim = sim
        self.log: list[tuple[float, str, str]] = []
        self.counts: dict[str, int] = {}
        self.s: dict[str, _State] = {f.name: _State(f, fault_rng(sim.seed, f.name)) for f in plan.faults}
        i = {f.name: f.intensity for f in plan.faults}
        self._episodes: dict[str, _Episodes] = {}
        for name, rate, lo, hi in (("camera_freeze", i.get("camera_freeze", 0) / 30.0, 0.5, 0.5 + 3 * i.get("camera_freeze", 0)),
                                   ("odom_slip", i.get("odom_slip", 0) / 15.0, 0.2, 0.2 + 1.3 * i.get("odom_slip", 0)),
                                   ("motor_stall", i.get("motor_stall", 0) / 60.0, 1.0, 1.0 + 4 * i.get("motor_stall", 0)),
                                   ("blocked_path", i.get("blocked_path", 0) / 90.0, 30.0, 150.0)):
            if name in self.s:
                self._episodes[name] = _Episodes(self.s[name].fault, self.s[name].rng, rate, lo, hi)
        # draws made once per run, in a fixed order per fault
        if "scan_blackout" in self.s:
            st = self.s["scan_blackout"]
            st.extra["centre"] = float(st.rng.uniform(-math.pi, math.pi))
            st.extra["half_width"] = math.radians(120.0) * st.fault.intensity / 2
        if "odom_bias" in self.s:
            st = self.s["odom_bias"]
            signs = st.rng.choice((-1.0, 1.0), size=2)
            st.extra["scale"] = (1.0 + 0.1 * st.fault.intensity * signs[0], 1.0 + 0.1 * st.fault.intensity * signs[1])
        if "kidnap" in self.s:
            st = self.s["kidnap"]
            f = st.fault
            hi = f.end if f.duration is not None else f.start + KIDNAP_OPEN_WINDOW
            st.extra["at"] = float(st.rng.uniform(f.start, hi))
            st.extra["done"] = False
        self._boxes: list[Box] = []
        self._lag_q: deque = deque()  # (due, (v, omega))
        self._lag_last_due = 0.0
        self._applied_cmd = (0.0, 0.0)
        self._depth_q: deque = deque()  # (due, DepthImage)
        self._depth_last_due = 0.0
        self._last_image: dict[str, object] = {}
        self._frozen: dict[str, object] | None = None
        self._slip: tuple[float, float, float] | None = None  # (distance factor, turn factor, rad per m)
        self._grasp: dict[int, list[float]] = {}  # ring body -> [moving time, threshold]
        self._coins_done: set[int] = set()
        self._free_region = None
        self._box_wanted, self._box_next_try = False, math.inf
        # faults that are a state while their window is open: logged when it opens and closes
        self._window_faults = [n for n in ("depth_noise", "scan_blackout", "odom_bias", "motor_lag") if n in self.s]

    # ------------------------------------------------------------------------------ log
    def inject(self, t: float, name: str, detail: str, *, count: bool = True) -> None:
        self.log.append((float(t), name, detail))
        if count:
            self.counts[name] = self.counts.get(name, 0) + 1

    def _i(self, name: str, t: float) -> float:
        """The fault's intensity when it is configured and active at ``t``, else 0."""
        st = self.s.get(name)
        return st.fault.intensity if st is not None and st.fault.active(t) else 0.0

    def report(self) -> dict:
        return {"spec": self.plan.spec,
                "injections": [[round(t, 3), n, d] for t, n, d in sorted(self.log, key=lambda e: e[0])],
                "counts": {n: self.counts.get(n, 0) for n in (f.name for f in self.plan.faults)}}

    # ------------------------------------------------------------------------------ per physics step
    def step(self, robot) -> None:
        """Called at the start of every physics step's after-physics hook."""
        t = robot.now()
        for name in self._window_faults:
            st = self.s[name]
            active = st.fault.active(t)
            if active and not st.on:
                st.on = True
                self.inject(t, name, self._window_detail(name))
            elif st.on and not active:
                st.on = False
                self.inject(t, name, "window ended", count=False)
        ep = self._episodes
        if "camera_freeze" in ep:
            new = ep["camera_freeze"].update(t)
            if new is not None:
                self._frozen = dict(self._last_image)
                self.inject(new[0], "camera_freeze", f"both streams frozen for {new[1] - new[0]:.2f} s")
            elif not ep["camera_freeze"].on(t):
                self._frozen = None
        if "odom_slip" in ep:
            new = ep["odom_slip"].update(t)
            if new is not None:
                self._slip = self._draw_slip()
                fs, ft, k = self._slip
                self.inject(new[0], "odom_slip", f"slip for {new[1] - new[0]:.2f} s: distance x{fs:.2f}, "
                                                 f"turn x{ft:.2f}, {k:+.2f} rad/m")
            elif not ep["odom_slip"].on(t):
                self._slip = None
        if "motor_stall" in ep:
            new = ep["motor_stall"].update(t)
            if new is not None:
                self.inject(new[0], "motor_stall", f"motors ignore commands for {new[1] - new[0]:.2f} s")
        if "kidnap" in self.s:
            self._kidnap(robot, t)
        if "blocked_path" in ep:
            self._blocked_path(robot, t)
        if "grasp_slip" in self.s and robot.arm._held:
            self._grasp_slip(robot, t)
        if "coin_bounce" in self.s and len(self._coins_done) < len(self.sim.scene.coins):
            self._coin_bounce(robot, t)
        while self._depth_q and self._depth_q[0][0] <= t + 1e-9:
            robot._img_q.append(self._depth_q.popleft()[1])

    def _window_detail(self, name: str) -> str:
        st = self.s[name]
        i = st.fault.intensity
        if name == "depth_noise":
            return f"depth noise x{1 + 4 * i:.2f}"
        if name == "scan_blackout":
            return (f"blind sector {math.degrees(2 * st.extra['half_width']):.0f} deg wide at bearing "
                    f"{math.degrees(st.extra['centre']):.0f} deg")
        if name == "odom_bias":
            s, w = st.extra["scale"]
            return f"odometry distance x{s:.3f}, turn x{w:.3f}"
        return f"commands {0.5 * i:.2f} s late"

    # ---------------------------------------------------------- free places (kidnap, blocked_path)
    def _region(self, robot):
        """Free cells, their distance (m) to the nearest non-free cell, and the free region's
        labels (computed once)."""
        if self._free_region is None:
            from scipy import ndimage

            g = self.sim.world.grid
            free = g.free
            dist = ndimage.distance_transform_edt(free) * g.resolution - g.resolution / 2
            labels, _ = ndimage.label(free)
            self._free_region = (dist, labels)
        return self._free_region

    def _place_ok(self, robot, x: float, y: float, radius: float, *, region: int, margin: float) -> bool:
        g = self.sim.world.grid
        r, c = g.world_to_cell(x, y)
        if not g.in_bounds(r, c):
            return False
        dist, labels = self._region(robot)
        if labels[r, c] != region or dist[r, c] < radius + margin:
            return False
        for w in self.sim.scene.wells:
            if math.hypot(x - w.x, y - w.y) < w.radius + radius + margin:
                return False
        for b in self._boxes:
            if math.hypot(x - b.x, y - b.y) < b.half * math.sqrt(2) + radius + margin:
                return False
        return True

    def _robot_region(self, robot) -> int:
        g = self.sim.world.grid
        x, y, _ = robot._true_pose()
        r, c = g.world_to_cell(x, y)
        _, labels = self._region(robot)
        return int(labels[r, c]) if g.in_bounds(r, c) else 0
