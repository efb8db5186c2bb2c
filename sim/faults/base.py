"""Mobile base faults (``GROUPS['base']``): odom_slip, odom_bias, motor_lag, motor_stall, kidnap."""

from __future__ import annotations

import math


class BaseFaults:
    """The base faults: measured odometry, the motors' velocity commands, and the kidnap.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def _draw_slip(self) -> tuple[float, float, float]:
        st = self.s["odom_slip"]
        i, rng = st.fault.intensity, st.rng
        over_s, over_t = rng.random(2) < 0.5
        fs = 1 + i * rng.uniform(0.5, 1.5) if over_s else max(0.0, 1 - i * rng.uniform(0.5, 1.0))
        ft = 1 + i * rng.uniform(0.5, 1.5) if over_t else max(0.0, 1 - i * rng.uniform(0.5, 1.0))
        k = i * float(rng.uniform(-1.0, 1.0))
        return float(fs), float(ft), k

    def odometry(self, t: float, ds: float, dth: float) -> tuple[float, float]:
        """One step's measured distance and turn, after the nominal model."""
        if "odom_bias" in self.s and self.s["odom_bias"].fault.active(t):
            s, w = self.s["odom_bias"].extra["scale"]
            ds, dth = ds * s, dth * w
        if self._slip is not None:
            fs, ft, k = self._slip
            dth = dth * ft + k * abs(ds)
            ds = ds * fs
        return ds, dth

    def command(self, t: float, cmd: tuple[float, float]) -> None:
        """A velocity command the robot just sent."""
        if "motor_lag" in self.s and self.s["motor_lag"].fault.active(t):
            delay = 0.5 * self.s["motor_lag"].fault.intensity * float(self.s["motor_lag"].rng.uniform(0.7, 1.3))
            due = max(t + delay, self._lag_last_due)
        else:
            due = max(t, self._lag_last_due)
        self._lag_last_due = due
        self._lag_q.append((due, cmd))

    def motor_target(self, t: float, cmd: tuple[float, float]) -> tuple[float, float]:
        """The command the motors follow this step (``cmd``: the latest the robot sent)."""
        if "motor_lag" in self.s:
            while self._lag_q and self._lag_q[0][0] <= t + 1e-9:
                self._applied_cmd = self._lag_q.popleft()[1]
            cmd = self._applied_cmd
        if "motor_stall" in self._episodes and self._episodes["motor_stall"].on(t):
            return (0.0, 0.0)
        return cmd

    # ------------------------------------------------------------------------------ kidnap
    def _kidnap(self, robot, t: float) -> None:
        st = self.s["kidnap"]
        if st.extra["done"] or t < st.extra["at"]:
            return
        st.extra["done"] = True
        i, rng = st.fault.intensity, st.rng
        d, dth = 2.0 * i, (math.pi / 2) * i * float(rng.choice((-1.0, 1.0)))
        x, y, yaw = robot._true_pose()
        region = self._robot_region(robot)
        rad = robot._cfg.radius
        for scale in (1.0, 0.75, 0.5, 0.25):
            for _ in range(24):
                a = float(rng.uniform(-math.pi, math.pi))
                nx, ny = x + scale * d * math.cos(a), y + scale * d * math.sin(a)
                if region and self._place_ok(robot, nx, ny, rad, region=region, margin=0.1):
                    robot._teleport(nx, ny, yaw + dth)
                    self.inject(t, "kidnap", f"moved {math.hypot(nx - x, ny - y):.2f} m and {dth:+.2f} rad, "
                                             f"from ({x:.2f}, {y:.2f}) to ({nx:.2f}, {ny:.2f})")
                    return
        self.inject(t, "kidnap", "no free place to put the robot down: not moved", count=False)
