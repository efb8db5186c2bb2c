"""Message types shared by the robot side and the simulator (the neutral layer).

These are the sensor messages a real robot's drivers would publish (stamped images, camera
intrinsics, laser scans, odometry, arm state, speech) and the detection types of perception.
They are plain frozen dataclasses over numpy arrays: no pybullet, no ROS.
Units: SI; angles in radians; poses ``(x, y, yaw)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: The six object colours of the arena, in a fixed order (class indices of colour classifiers).
COLOURS: tuple[str, ...] = ("black", "white", "red", "green", "blue", "yellow")
HAIR_LENGTHS: tuple[str, ...] = ("short", "long")
HAIR_COLOURS: tuple[str, ...] = ("dark", "bright")
OBJECT_TYPES: tuple[str, ...] = ("face", "ring", "cylinder")


@dataclass(frozen=True)
class CameraInfo:
    """Pinhole intrinsics and the fixed mount of the RGB-D camera on the base.

    fx = fy = (height / 2) / tan(fov_v / 2); cx = width / 2, cy = height / 2 - 1 (pybullet's
    TinyRenderer samples integer pixel positions and flips rows). The optical frame is x right,
    y down, z forward. ``mount`` is the camera position (x forward, y left, z up) in the base frame
    and its pitch (positive looks down), in metres and radians.
    """

    width: int
    height: int
    fov_v: float
    near: float
    far: float
    max_range: float
    mount_xyz: tuple[float, float, float]
    mount_pitch: float = 0.0
    frame_id: str = "camera"

    @property
    def fy(self) -> float:
        return (self.height / 2.0) / math.tan(self.fov_v / 2.0)

    @property
    def fx(self) -> float:
        return self.fy

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.height / 2.0 - 1.0

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class RgbImage:
    """An RGB frame: uint8 array (H, W, 3), stamped with its own capture time (s)."""

    stamp: float
    data: np.ndarray
    seq: int = 0
    frame_id: str = "camera"


@dataclass(frozen=True, eq=False)
class DepthImage:
    """A depth frame: float32 array (H, W) of depth along the optical axis in metres.

    NaN where there is no return (beyond ``max_range`` or nothing hit). Stamped with its own
    capture time, which need not equal any RGB frame's stamp.
    """

    stamp: float
    data: np.ndarray
    seq: int = 0
    frame_id: str = "camera"


@dataclass(frozen=True, eq=False)
class LaserScan:
    """A planar laser scan (sensor_msgs/LaserScan semantics), counter-clockwise from angle_min.

    ``ranges`` in metres, as REP 117 has them: ``+inf`` where nothing was hit within range_max,
    ``-inf`` where something was closer than range_min (too close to measure), NaN for an invalid
    reading (a fault); a consumer keeps only the finite readings within the limits. The scanner
    (frame ``frame_id``) sits at ``mount_xy`` in the base frame, facing forward.
    """

    stamp: float
    angle_min: float
    angle_increment: float
    ranges: np.ndarray
    range_min: float
    range_max: float
    mount_xy: tuple[float, float] = (0.0, 0.0)
    frame_id: str = "laser"

    @property
    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))


@dataclass(frozen=True)
class Odometry:
    """Wheel odometry (nav_msgs/Odometry semantics): the pose of ``child_frame_id`` (the base
    frame) integrated in ``frame_id`` (the odom frame, which starts at (0, 0, 0)) and the measured
    body velocities in the base frame, at ``stamp``."""

    stamp: float
    x: float
    y: float
    yaw: float
    v: float
    omega: float
    frame_id: str = "odom"
    child_frame_id: str = "base_footprint"

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


@dataclass(frozen=True)
class ArmState:
    """The arm's own sensing: joint positions (rad or m) and velocities by joint name, the load
    measured at the hook (newtons, gravity of what hangs on it), and coins left in the dispenser."""

    stamp: float
    positions: dict
    velocities: dict
    hook_load: float
    coins_left: int


@dataclass(frozen=True)
class Utterance:
    """Something heard: the text and when it was heard."""

    stamp: float
    text: str


@dataclass(frozen=True, eq=False)
class GalleryEntry:
    """A known person as the robot is told: name, face image (uint8 grey, 25x25 LFW), role
    (``gargamel`` or ``woman``) and hair attributes (``None`` where not given)."""

    name: str
    face: np.ndarray
    role: str
    hair_length: str | None = None
    hair_colour: str | None = None


@dataclass(frozen=True, eq=False)
class ObjectDetection:
    """One detection of one object in one frame pair (map frame)."""

    stamp: float
    type: str
    position: tuple[float, float, float]
    approach: tuple[float, float, float] | None = None
    colour_rgb: tuple[float, float, float] | None = None
    colour_label: str | None = None
    identity: str | None = None
    identity_score: float | None = None
    image: np.ndarray | None = None
    frame_seq: int = 0
    quality: float = 1.0
    extra: dict = field(default_factory=dict)
