"""Parameters of the simulated robot, its sensors and their noise (frozen dataclasses)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from robot_api.platform import ROBOT_RADIUS


@dataclass(frozen=True)
class NoiseConfig:
    """Sensor and odometry noise.

    Odometry: each physics step the travelled distance ds and turn dtheta are measured as
    ``ds * (1 + e_s) + N(0, linear_noise**2 * |ds|)`` and
    ``dtheta * (1 + e_t) + N(0, angular_noise**2 * |dtheta| + angular_per_metre**2 * |ds|)``,
    where the scale errors e_s ~ N(0, linear_scale_sigma), e_t ~ N(0, angular_scale_sigma) are
    drawn once per run (a real base's miscalibrated wheel radius and track).
    Depth: Kinect axial noise, sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m, times ``depth_scale``.
    """

    linear_scale_sigma: float = 0.01
    angular_scale_sigma: float = 0.02
    linear_noise: float = 0.01  # m per sqrt(m)
    angular_noise: float = 0.02  # rad per sqrt(rad)
    angular_per_metre: float = 0.01  # rad per sqrt(m)
    scan_sigma: float = 0.01  # m
    depth_scale: float = 1.0
    rgb_sigma: float = 2.0  # grey levels

    @classmethod
    def profile(cls, name: str) -> "NoiseConfig":
        """``none``, ``default`` or ``harsh``."""
        if name == "none":
            return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if name == "default":
            return cls()
        if name == "harsh":
            return cls(0.03, 0.05, 0.03, 0.05, 0.03, 0.03, 2.0, 6.0)
        raise ValueError(f"noise profile: expected none, default or harsh, got {name!r}")


@dataclass(frozen=True)
class CameraConfig:
    width: int = 320
    height: int = 240
    fov_v: float = math.radians(60.0)
    near: float = 0.05
    far: float = 12.0
    min_range: float = 0.2  # no depth closer than this (NaN)
    max_range: float = 5.0  # no depth farther than this (NaN)
    mount_xyz: tuple[float, float, float] = (0.10, 0.0, 0.35)
    mount_pitch: float = 0.0
    depth_lag: float = 0.03  # depth frames are captured this long after their RGB frame (s)


@dataclass(frozen=True)
class ScanConfig:
    beams: int = 360
    range_min: float = 0.12
    range_max: float = 8.0
    height: float = 0.20
    rate: float = 10.0
    mount_xy: tuple[float, float] = (0.0, 0.0)
    # how beams are cast: "plane" (sim/laser.py: the true geometry's cross-section at the scan
    # height, compiled; pybullet for a scan where an unmodelled shape cuts the plane) or "bullet"
    # (pybullet's rayTestBatch for every scan: the reference the plane model is tested against)
    model: str = "plane"


@dataclass(frozen=True)
class ArmConfig:
    """A side arm: a horizontal tine on the robot's right, raised by a lift and pushed out by an
    extension. With extension 0 the tine's tip is ``tip_reach`` to the right of the base centre
    (inside the footprint); full extension adds ``extend_max``."""

    lift_range: tuple[float, float] = (0.15, 0.60)  # tine height above the floor (m)
    extend_max: float = 0.25
    tip_reach: float = 0.14
    tine_length: float = 0.20
    tine_thickness: float = 0.02
    lift_speed: float = 0.15  # m/s
    extend_speed: float = 0.15  # m/s
    forward_offset: float = 0.0  # tine's x in the base frame
    coins: int = 3
    stow_lift: float = 0.30


@dataclass(frozen=True)
class RobotConfig:
    radius: float = ROBOT_RADIUS
    body_height: float = 0.25
    clearance: float = 0.01  # bottom of the body above the floor
    mass: float = 5.0
    v_max: float = 0.6
    omega_max: float = 2.0
    a_max: float = 1.0  # m/s^2
    alpha_max: float = 4.0  # rad/s^2
    traction: float = 3.0  # force bound as a multiple of mass * a_max
    odom_rate: float = 50.0
    camera: CameraConfig = field(default_factory=CameraConfig)
    scan: ScanConfig = field(default_factory=ScanConfig)
    arm: ArmConfig = field(default_factory=ArmConfig)


@dataclass(frozen=True)
class SimConfig:
    physics_hz: float = 240.0
    # the longest physics step, in ticks of 1 / physics_hz, taken while nothing needs the fine rate
    # (the base drives clear of every obstacle or stands, the arm is still, no coin or loose ring
    # moves: ``SimRobot._quiet``); steps end on the ticks of scans and camera frames and odometry is
    # interpolated inside them, so every message keeps its fine-rate stamp. 1: every step at
    # physics_hz. 8: 30 Hz, three steps a scan.
    max_stride: int = 8
    robot: RobotConfig = field(default_factory=RobotConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    light_direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    speech_reply_delay: tuple[float, float] = (0.6, 1.6)  # s after the robot finishes speaking

    def with_noise(self, name: str) -> "SimConfig":
        return replace(self, noise=NoiseConfig.profile(name))

    def with_scan_model(self, model: str) -> "SimConfig":
        """The same configuration with the laser cast by ``plane`` or ``bullet`` (``ScanConfig.model``)."""
        return replace(self, robot=replace(self.robot, scan=replace(self.robot.scan, model=model)))
