"""The robot side's only view of the robot: the ``Robot`` protocol.

Behaviours talk to the robot through this protocol and nothing else. It offers what a real
TurtleBot would: a clock, velocity commands, wheel odometry, RGB-D frames, laser scans, an arm,
speech, the static map, the gallery of known people and the initial pose guess. There is no
true pose and no object list here: ground truth lives on the simulator's ``truth`` object,
which only scoring and test harnesses use.

The simulator (``sim.robot.SimRobot``) satisfies this protocol without importing it; tests
satisfy it with small fakes. Importing this module needs no pybullet.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

from robot_api.messages import (ArmState, CameraInfo, DepthImage, GalleryEntry, LaserScan, Odometry,
                                RgbImage, Utterance)

#: Arm joint names, in the order of ``ArmState.positions``.
ARM_JOINTS: tuple[str, ...] = ("arm_lift", "arm_extend")


@runtime_checkable
class Arm(Protocol):
    """The side arm: a lift (prismatic, metres above the floor of the tine) and an extension
    (prismatic, metres the tine reaches out to the right beyond its stowed position), a hook at
    the tine's tip and a coin dispenser."""

    def command(self, *, lift: float | None = None, extend: float | None = None) -> None:
        """Set joint targets (metres); the joints move there at their speed limits."""

    def state(self) -> ArmState:
        """Joint positions and velocities, the load on the hook, coins left."""

    def release_coin(self) -> bool:
        """Drop one coin from the tine tip; False when none are left."""

    def drop_ring(self) -> bool:
        """Open the hook: what hangs on it falls; False when nothing did."""

    def limits(self) -> dict[str, tuple[float, float]]:
        """Joint limits by name (metres)."""


@runtime_checkable
class Robot(Protocol):
    """Everything the robot side may know and do."""

    arm: Arm

    def now(self) -> float:
        """Simulated time (s) of the robot's clock."""

    def cmd_vel(self, v: float, omega: float) -> None:
        """Command forward speed (m/s) and turn rate (rad/s); held until the next command.
        The base applies its speed and acceleration limits."""

    def read_odometry(self) -> list[Odometry]:
        """Odometry messages published since the last call, oldest first."""

    def read_scans(self) -> list[LaserScan]:
        """Laser scans published since the last call, oldest first."""

    def camera_info(self) -> CameraInfo:
        """The camera's intrinsics and mount."""

    def set_camera_rate(self, hz: float) -> None:
        """Stream RGB-D frames at ``hz`` (0 stops the camera; nothing is rendered then)."""

    def read_images(self) -> list[RgbImage | DepthImage]:
        """RGB and depth frames published since the last call, by stamp (each has its own)."""

    def say(self, text: str) -> None:
        """Speak a sentence."""

    def show(self, image: np.ndarray) -> None:
        """Show a picture on the robot's screen (e.g. a face crop)."""

    def listen(self) -> Utterance | None:
        """The next thing heard since the last call, or None (never blocks)."""

    def static_map(self) -> Any:
        """The static occupancy map (a ``navigation.grid.OccupancyGrid``: map_server semantics)."""

    def gallery(self) -> Sequence[GalleryEntry]:
        """The known people: name, face image, role, hair."""

    def initial_pose_guess(self) -> tuple[float, float, float]:
        """The rough start pose the robot is told (map frame)."""


@runtime_checkable
class Detector(Protocol):
    """An object detector on one registered RGB-D pair (faces, rings, wells, coins): what
    ``behaviours.sense.ObjectsFromRgbd`` runs on every pair once the robot is localized.

    ``rgb``: (H, W, 3) uint8 (None for a depth-only detector); ``depth``: (H, W) float32 metres
    along the optical axis, NaN for no return, registered to ``rgb``; ``pose``: the camera's base
    pose (x, y, yaw) in the map frame when the pair was taken; ``stamp``, ``seq``: the pair's.
    Returns the objects seen, in the map frame (``robot_api.messages.ObjectDetection``); a frame
    it cannot use gives an empty list, never an exception.
    """

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray, pose: tuple[float, float, float], *,
               stamp: float = 0.0, seq: int = 0) -> list: ...
