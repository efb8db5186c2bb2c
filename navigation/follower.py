"""Path following on the pose estimate with velocity commands.

- :class:`PurePursuit`: a regulated pure pursuit (Macenski et al. 2023, Nav2's RPP): a lookahead
  that grows with speed, speed regulated down on tight curvature and near obstacles, rotation in
  place toward the path at the start and toward the goal heading at the end.
- :class:`FinalPose`: a precise final-pose controller (polar coordinates, Siegwart & Nourbakhsh,
  *Introduction to Autonomous Mobile Robots* 3.6) for lattice goals: ends within 2 cm and 2 degrees.
- :class:`ProgressChecker`: no progress for ``time_allowance`` seconds means failure.
- :func:`limit_outward_push`: a command slowed (its curvature kept) so that a load carried beside
  the base is pushed outward at most so hard (a ring on the arm's tine slides off its tip).
- :class:`PathExecutor`: a planned path driven to its goal: pure pursuit along it and, for a goal
  that needs the final pose precisely (arm work), the hand-over to :class:`FinalPose` near the
  goal. The mission's ``Approach`` and the benchmarks drive paths with it.

Each controller is stepped by the caller, ``step(pose, now) -> Command``; none of them blocks.
Poses ``(x, y, yaw)`` in the map frame (m, rad); commands (v m/s, omega rad/s).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from robot_api.geometry import wrap_angle


class Status(enum.Enum):
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass(frozen=True)
class Command:
    v: float
    omega: float
    status: Status = Status.RUNNING
    reason: str = ""


@dataclass(frozen=True)
class PurePursuitParams:
    v_max: float = 0.5
    omega_max: float = 1.5
    lookahead_time: float = 1.0  # s: lookahead = v * this, clipped to [min, max]
    min_lookahead: float = 0.25
    max_lookahead: float = 0.6
    regulated_min_radius: float = 0.6  # m: slower below this turning radius
    min_speed: float = 0.06
    obstacle_slow_distance: float = 0.35  # m of clearance below which speed drops
    approach_distance: float = 0.35  # m from the goal where speed drops with distance
    rotate_to_path_angle: float = math.radians(45)
    goal_xy_tolerance: float = 0.06
    goal_yaw_tolerance: float = math.radians(4)
    use_goal_heading: bool = True
    rotate_gain: float = 2.0


class PurePursuit:
    """Regulated pure pursuit along a path.

    Args:
        path: (N, 2) or (N, 3) array of path points (x, y[, yaw]) in the map frame; the goal
            heading is the last yaw if given.
        params: controller parameters.
        clearance: optional function (x, y) -> distance to the nearest obstacle (m), for the
            obstacle speed regulation.
    """

    def __init__(self, path, params: PurePursuitParams | None = None,
                 clearance: Callable[[float, float], float] | None = None):
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[0] < 1 or path.shape[1] < 2:
            raise ValueError("path: expected an (N, 2) or (N, 3) array with N >= 1")
        self.path = path[:, :2]
        self.goal_yaw = float(path[-1, 2]) if path.shape[1] >= 3 else None
        self.p = params or PurePursuitParams()
        self.clearance = clearance
        self._idx = 0  # segment of the robot's projection onto the path (never decreases)
        self._s_robot = 0.0  # arc length of that projection (m)
        self._arrived_xy = False
        seg = np.diff(self.path, axis=0)
        self._s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])

    @property
    def remaining(self) -> float:
        return float(self._s[-1] - self._s_robot)

    def _project(self, x: float, y: float) -> float:
        """Arc length of the robot's projection onto the path (monotonic: never jumps back)."""
        n = len(self.path)
        if n == 1:
            return 0.0
        lo = self._idx
        hi = min(n - 1, lo + 60)
        a = self.path[lo:hi]
        b = self.path[lo + 1:hi + 1]
        ab = b - a
        L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
        t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0.0, 1.0)
        px, py = a[:, 0] + t * ab[:, 0], a[:, 1] + t * ab[:, 1]
        k = int(np.argmin(np.hypot(px - x, py - y)))
        self._idx = lo + k
        s = float(self._s[self._idx] + t[k] * math.sqrt(L2[k]))
        self._s_robot = max(self._s_robot, s)
        return self._s_robot

    def _lookahead_point(self, x: float, y: float, lookahead: float) -> np.ndarray:
        target = self._project(x, y) + lookahead
        j = int(np.searchsorted(self._s, target))
        if j >= len(self.path):
            return self.path[-1]
        if j == 0:
            return self.path[0]
        s_a, s_b = self._s[j - 1], self._s[j]
        t = 0.0 if s_b == s_a else (target - s_a) / (s_b - s_a)
        return self.path[j - 1] + t * (self.path[j] - self.path[j - 1])

    def step(self, pose, now: float | None = None) -> Command:
        p = self.p
        x, y, yaw = pose
        gx, gy = self.path[-1]
        dist_goal = math.hypot(gx - x, gy - y)
        self._project(x, y)
        if self._arrived_xy or (dist_goal <= p.goal_xy_tolerance and self.remaining <= p.max_lookahead):
            self._arrived_xy = True
            if not p.use_goal_heading or self.goal_yaw is None:
                return Command(0.0, 0.0, Status.SUCCEEDED)
            err = wrap_angle(self.goal_yaw - yaw)
            if abs(err) <= p.goal_yaw_tolerance:
                return Command(0.0, 0.0, Status.SUCCEEDED)
            return Command(0.0, float(np.clip(p.rotate_gain * err, -p.omega_max, p.omega_max)))
        lookahead = float(np.clip(p.v_max * p.lookahead_time, p.min_lookahead, p.max_lookahead))
        tx, ty = self._lookahead_point(x, y, lookahead)
        dx, dy = tx - x, ty - y
        lx = math.cos(yaw) * dx + math.sin(yaw) * dy
        ly = -math.sin(yaw) * dx + math.cos(yaw) * dy
        heading_err = math.atan2(ly, lx)
        if abs(heading_err) > p.rotate_to_path_angle:  # rotate in place toward the path first
            return Command(0.0, float(np.clip(p.rotate_gain * heading_err, -p.omega_max, p.omega_max)))
        l2 = lx * lx + ly * ly
        curvature = 2.0 * ly / l2 if l2 > 1e-9 else 0.0
        v = p.v_max
        if abs(curvature) > 1e-9 and 1.0 / abs(curvature) < p.regulated_min_radius:
            v *= (1.0 / abs(curvature)) / p.regulated_min_radius
        if self.clearance is not None:
            c = self.clearance(x, y)
            if c < p.obstacle_slow_distance:
                v *= max(c / p.obstacle_slow_distance, 0.0)
        remaining = max(self.remaining, dist_goal)
        if remaining < p.approach_distance:
            v *= remaining / p.approach_distance
        v = max(v, p.min_speed)
        omega = float(np.clip(v * curvature, -p.omega_max, p.omega_max))
        if abs(omega) == p.omega_max and curvature != 0:
            v = abs(omega / curvature)
        return Command(v, omega)


@dataclass(frozen=True)
class FinalPoseParams:
    k_rho: float = 0.8
    k_alpha: float = 2.5
    k_beta: float = -0.6
    v_max: float = 0.15
    omega_max: float = 1.0
    xy_tolerance: float = 0.012  # m: success needs the position within this
    yaw_tolerance: float = math.radians(1.2)
    min_v: float = 0.02
    arrive_xy: float = 0.006  # m: translation stops within this; beyond xy_tolerance it resumes
    min_omega: float = 0.15  # rad/s: least turn rate of the final rotation (static friction)
    near_xy: float = 0.05  # m: within this, point at the goal and drive straight (no polar law)
    near_align: float = math.radians(15)  # ... turning in place first while the goal is further off


class FinalPose:
    """Drive precisely to a goal pose: polar-coordinate control, then a final rotation.

    Stable for k_rho > 0, k_beta < 0, k_alpha > k_rho; drives backwards when the goal is behind.
    Translation stops within ``arrive_xy`` of the goal and the robot turns to the goal heading;
    success needs the heading within ``yaw_tolerance`` *and* the position still within
    ``xy_tolerance`` (the estimate may move while turning), else the approach resumes. The
    hysteresis between the two keeps it from dithering, and the success bound is the one the
    caller relies on (before, success was declared up to 2.5 ``xy_tolerance`` = 3 cm away).

    Within ``near_xy`` the polar law gives way to turn-then-drive toward the goal point: with
    ``min_v`` and ``omega_max`` the polar law alone can orbit a goal that is beside the robot at
    a radius of ``min_v / omega_max`` (2 cm) for ever.
    """

    def __init__(self, goal, params: FinalPoseParams | None = None):
        self.goal = tuple(float(v) for v in goal)
        self.p = params or FinalPoseParams()
        self._at_xy = False

    def step(self, pose, now: float | None = None) -> Command:
        p = self.p
        x, y, yaw = pose
        gx, gy, gyaw = self.goal
        dx, dy = gx - x, gy - y
        rho = math.hypot(dx, dy)
        if rho <= p.arrive_xy:
            self._at_xy = True
        elif rho > p.xy_tolerance:
            self._at_xy = False  # hysteresis: drifting back out re-engages the approach
        if self._at_xy:
            err = wrap_angle(gyaw - yaw)
            if abs(err) <= p.yaw_tolerance:
                return Command(0.0, 0.0, Status.SUCCEEDED)
            w = float(np.clip(2.0 * err, -p.omega_max, p.omega_max))
            if abs(w) < p.min_omega:
                w = math.copysign(p.min_omega, err)
            return Command(0.0, w)
        alpha = wrap_angle(math.atan2(dy, dx) - yaw)
        direction = 1.0
        if abs(alpha) > math.pi / 2:  # the goal is behind: drive backwards
            direction = -1.0
            alpha = wrap_angle(alpha + math.pi)
        v = direction * max(min(p.k_rho * rho, p.v_max), p.min_v)
        if rho < p.near_xy:  # near: point at the goal (turning in place if needed), then straight in
            w = float(np.clip(p.k_alpha * alpha, -p.omega_max, p.omega_max))
            if abs(alpha) > p.near_align:
                if abs(w) < p.min_omega:
                    w = math.copysign(p.min_omega, alpha)
                return Command(0.0, w)
            return Command(float(v), w)
        beta = wrap_angle(gyaw - yaw - alpha)
        w = p.k_alpha * alpha + p.k_beta * beta
        return Command(float(v), float(np.clip(w, -p.omega_max, p.omega_max)))


class PathExecutor:
    """Drives a planned path to its goal: pure pursuit along ``poses`` (the last pose's heading
    replaced by the goal's) and, with ``final``, the hand-over to :class:`FinalPose` once within
    ``fine_switch`` m of the goal, or when the pursuit ends first; that controller ends within
    2 cm and 2 degrees. ``stage`` is ``"follow"`` or ``"final"``.

    ``step(pose, now)`` returns the controller's :class:`Command` (SUCCEEDED at the goal), or None
    on the tick the pursuit ends and the final controller takes over (no new command then).
    """

    def __init__(self, poses, goal, *, params: PurePursuitParams | None = None,
                 clearance: Callable[[float, float], float] | None = None, final: bool = False,
                 fine_switch: float = 0.25, final_params: FinalPoseParams | None = None):
        poses = np.array(poses, dtype=float)
        poses[-1, 2] = goal[2]
        self.goal = tuple(float(v) for v in goal)
        self.poses = poses
        self.final, self.fine_switch = final, fine_switch
        self.final_params = final_params
        self._ctrl = PurePursuit(poses, params, clearance=clearance)
        self.stage = "follow"

    def ahead(self) -> np.ndarray:
        """The path's poses from the robot's projection on it onwards (the whole path once the
        final controller drives)."""
        return self.poses[self._ctrl._idx:] if self.stage == "follow" else self.poses[-1:]

    def _hand_over(self) -> None:
        self._ctrl = FinalPose(self.goal, self.final_params)
        self.stage = "final"

    def step(self, pose, now: float) -> Command | None:
        if self.final and self.stage == "follow" and \
                math.hypot(pose[0] - self.goal[0], pose[1] - self.goal[1]) <= self.fine_switch:
            self._hand_over()
        cmd = self._ctrl.step(pose, now)
        if cmd.status is Status.SUCCEEDED and self.final and self.stage == "follow":
            self._hand_over()
            return None
        return cmd


def limit_outward_push(v: float, omega: float, radius: float, a_max: float) -> tuple[float, float]:
    """(v, omega) scaled down together, so that the path's curvature is kept, until a point
    ``radius`` m to the robot's right feels at most ``a_max`` m/s^2 of push outward (to the right).

    Driving at (v, omega), that point moves at v + omega r and needs a centripetal acceleration of
    omega (v + omega r) toward the left; a load resting on a rod that points right (the arm's
    tine) is held to it by friction alone, so it is pushed outward, toward the rod's tip, by that
    much: turning in place either way, and driving round to the left. Turning right while driving
    pushes it inward (a negative push, not limited). Scaling both by k scales the push by k^2.
    """
    push = omega * (v + omega * radius)
    if push <= a_max:
        return v, omega
    k = math.sqrt(a_max / push)
    return v * k, omega * k


@dataclass(frozen=True)
class ProgressParams:
    time_allowance: float = 10.0  # s without progress before failing
    min_distance: float = 0.1  # m that counts as progress
    min_rotation: float = math.radians(20)  # rad that counts as progress


class ProgressChecker:
    """Fails when the robot has neither moved ``min_distance`` nor turned ``min_rotation`` in
    ``time_allowance`` seconds of simulated time."""

    def __init__(self, params: ProgressParams | None = None):
        self.p = params or ProgressParams()
        self._ref = None
        self._t = None

    def reset(self) -> None:
        self._ref = None

    def check(self, pose, now: float) -> bool:
        """True while progressing (or within the allowance); False once stuck too long."""
        if self._ref is None:
            self._ref, self._t = tuple(pose), now
            return True
        x0, y0, a0 = self._ref
        if math.hypot(pose[0] - x0, pose[1] - y0) >= self.p.min_distance or abs(wrap_angle(pose[2] - a0)) >= self.p.min_rotation:
            self._ref, self._t = tuple(pose), now
            return True
        return now - self._t <= self.p.time_allowance


# ------------------------------------------------------------------------------ recovery primitives


class BackUp:
    """Drive straight backwards ``distance`` m at ``speed`` (measured on the pose estimate)."""

    def __init__(self, distance: float = 0.15, speed: float = 0.1, budget: float = 5.0):
        self.distance, self.speed, self.budget = distance, speed, budget
        self._start = None

    def step(self, pose, now: float) -> Command:
        if self._start is None:
            self._start = (tuple(pose), now)
        (x0, y0, _), t0 = self._start
        if math.hypot(pose[0] - x0, pose[1] - y0) >= self.distance:
            return Command(0.0, 0.0, Status.SUCCEEDED)
        if now - t0 > self.budget:
            return Command(0.0, 0.0, Status.FAILED, "back up: no room behind")
        return Command(-self.speed, 0.0)


class Spin:
    """Turn in place by ``angle`` rad (sign gives the direction)."""

    def __init__(self, angle: float = math.pi / 2, speed: float = 1.0, budget: float = 10.0):
        self.angle, self.speed, self.budget = angle, speed, budget
        self._turned = 0.0
        self._last = None
        self._t0 = None

    def step(self, pose, now: float) -> Command:
        if self._last is None:
            self._last, self._t0 = pose[2], now
        self._turned += wrap_angle(pose[2] - self._last)
        self._last = pose[2]
        if abs(self._turned) >= abs(self.angle) - math.radians(2):
            return Command(0.0, 0.0, Status.SUCCEEDED)
        if now - self._t0 > self.budget:
            return Command(0.0, 0.0, Status.FAILED, "spin: blocked")
        return Command(0.0, math.copysign(self.speed, self.angle))


class Wait:
    """Stand still for ``duration`` s."""

    def __init__(self, duration: float = 2.0):
        self.duration = duration
        self._t0 = None

    def step(self, pose, now: float) -> Command:
        if self._t0 is None:
            self._t0 = now
        if now - self._t0 >= self.duration:
            return Command(0.0, 0.0, Status.SUCCEEDED)
        return Command(0.0, 0.0)
