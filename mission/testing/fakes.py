"""Test doubles of the Robot protocol and of the robot side's localization and tracker.

``FakeRobot`` is a kinematic unicycle on a small occupancy grid with a clock the test advances
(``step(dt)``); its odometry is exact, it has no camera frames (perception is faked by
``FakeTracker``), its laser scans (``scan_beams``: off by default) are cast on its own map, its
arm moves joints toward their targets at a fixed speed and scripted arm results can be queued
(``FakeArm.script``), and people answer from a script when the robot stands in front of them
(``Person.hears``: anywhere, for a test whose approaches are mocks).

Every public method of ``FakeRobot`` and ``FakeArm`` has the signature of the ``robot_api.protocol``
method it implements (``tests/test_testkit.py`` checks them against the protocol and ``SimRobot``).
Nothing here imports the simulator or pybullet.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import py_trees

from behaviours.services import RobotServices
from navigation.grid import OccupancyGrid
from robot_api.geometry import compose, wrap_angle
from robot_api.messages import ArmState, CameraInfo, DepthImage, GalleryEntry, LaserScan, Odometry, RgbImage, Utterance


def room_grid(cols: int = 120, rows: int = 80, res: float = 0.05) -> OccupancyGrid:
    """A 6 m x 4 m room (walls at x = 0.1 and 5.9, y = 0.1 and 3.9), origin (0, 0)."""
    d = np.zeros((rows, cols), dtype=np.int8)
    d[:2, :] = d[-2:, :] = d[:, :2] = d[:, -2:] = 100
    return OccupancyGrid(d, res, (0.0, 0.0, 0.0))


class FakeArm:
    SPEED = 0.2  # m/s

    def __init__(self, robot: "FakeRobot", *, coins: int = 3, stuck: bool = False):
        self.robot = robot
        self.pos = {"arm_lift": 0.3, "arm_extend": 0.0}
        self.target = dict(self.pos)
        self.coins = coins
        self.stuck = stuck
        self.load = 0.0
        self.released = []
        self.dropped = 0  # rings put down
        self.hung = 0  # rings hung back on a peg
        self.pegs = True  # False: a ring lowered where rings hang is not taken back (a bent peg)
        self.commands = []
        self.hook_height: float | None = None  # a ring hangs here (tine height) where the fake picks it
        #: scripted hook results: ``hold()`` puts a ring on the hook now (the load a ring weighs)
        self.ring_load = 0.49

    def hold(self) -> None:
        """A ring hangs on the hook from now on (a scripted pick's result)."""
        self.load = self.ring_load

    def limits(self) -> dict[str, tuple[float, float]]:
        return {"arm_lift": (0.15, 0.6), "arm_extend": (0.0, 0.25)}

    def command(self, *, lift: float | None = None, extend: float | None = None) -> None:
        self.commands.append((lift, extend))
        if lift is not None:
            self.target["arm_lift"] = lift
        if extend is not None:
            self.target["arm_extend"] = extend

    def step(self, dt):
        if self.stuck:
            return
        before = self.pos["arm_lift"]
        for k in self.pos:
            d = self.target[k] - self.pos[k]
            self.pos[k] += max(-self.SPEED * dt, min(self.SPEED * dt, d))
        h = self.hook_height
        # the tine, reaching out to where the ring hangs, rose through the ring's hole height
        if h is not None and 0.22 <= self.pos["arm_extend"] <= 0.26 and before < h + 0.03 <= self.pos["arm_lift"]:
            self.load = self.ring_load
        # a ring on the tine, reaching out to where rings hang, lowered through that height: the
        # peg takes it back
        elif h is not None and self.pegs and self.load and 0.22 <= self.pos["arm_extend"] <= 0.26 and \
                self.pos["arm_lift"] <= h + 0.03 < before:
            self.load = 0.0
            self.hung += 1

    def state(self) -> ArmState:
        return ArmState(self.robot.t, dict(self.pos), {k: 0.0 for k in self.pos}, self.load, self.coins)

    def drop_ring(self) -> bool:
        had = self.load > 0
        self.load = 0.0
        self.dropped += had
        return had

    def release_coin(self) -> bool:
        if self.coins <= 0:
            return False
        self.coins -= 1
        self.released.append(self.robot.pose)
        return True


@dataclass
class Person:
    name: str
    face_xy: tuple[float, float]
    normal: tuple[float, float]
    answers: dict = field(default_factory=dict)  # topic -> answer text
    #: (x, y, yaw) of the robot -> whether she hears it there; None: within 1 m and 60 degrees of
    #: her normal; ``anywhere``: wherever the robot is (its approaches mocked, it never comes near)
    hears: Callable | None = None


def anywhere(pose) -> bool:
    """``Person.hears`` for a person who hears the robot wherever it is."""
    return True


class FakeRobot:
    """Implements robot_api.protocol.Robot for tests.

    ``scan_beams``: beams of the laser scan cast on ``grid`` from the true pose after every step
    (0: no scans, the default; the ``FakeLocalizer`` needs none).
    """

    SCAN_RANGE = (0.1, 8.0)  # m, the scanner's limits

    def __init__(self, pose=(1.0, 1.0, 0.0), grid: OccupancyGrid | None = None, gallery=(), people=(), *,
                 scan_beams: int = 0):
        self.grid = grid or room_grid()
        self.pose = tuple(pose)
        self.start = tuple(pose)
        self.t = 0.0
        self.cmd = (0.0, 0.0)
        self.cmds: list[tuple[float, float]] = []
        self.arm = FakeArm(self)
        self._gallery = tuple(gallery)
        self.people = list(people)
        self.said: list[str] = []
        self.shown = []
        self._heard: list[Utterance] = []
        self._odom: list[Odometry] = []
        self._scans: list[LaserScan] = []
        self.scan_beams = scan_beams
        self.blocked = False  # when True the base does not move (stuck against something)
        self.camera_rate = 0.0

    # ---- protocol
    def now(self) -> float:
        return self.t

    def cmd_vel(self, v: float, omega: float) -> None:
        self.cmd = (float(v), float(omega))
        self.cmds.append(self.cmd)

    def read_odometry(self) -> list[Odometry]:
        out, self._odom = self._odom, []
        return out

    def read_scans(self) -> list[LaserScan]:
        out, self._scans = self._scans, []
        return out

    def camera_info(self) -> CameraInfo:
        return CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.1, 0.0, 0.35))

    def set_camera_rate(self, hz: float) -> None:
        self.camera_rate = hz

    def read_images(self) -> list[RgbImage | DepthImage]:
        return []

    def say(self, text: str) -> None:
        self.said.append(text)
        for p in self._listeners():  # the first who hears it and has an answer to it answers
            ans = self._answer(p, text)
            if ans is not None:
                self._heard.append(Utterance(self.t + 1.0, ans))
                break

    def show(self, image: np.ndarray) -> None:
        self.shown.append(image)

    def listen(self) -> Utterance | None:
        if self._heard and self._heard[0].stamp <= self.t + 1e-9:
            return self._heard.pop(0)
        return None

    def static_map(self) -> OccupancyGrid:
        return self.grid

    def gallery(self) -> tuple[GalleryEntry, ...]:
        return self._gallery

    def initial_pose_guess(self) -> tuple[float, float, float]:
        return self.start

    # ---- test side
    def _listeners(self) -> list[Person]:
        x, y, yaw = self.pose
        out = []
        for p in self.people:
            dx, dy = x - p.face_xy[0], y - p.face_xy[1]
            d = math.hypot(dx, dy)
            if p.hears is not None:
                if p.hears(self.pose):
                    out.append(p)
            elif d <= 1.0 and (dx * p.normal[0] + dy * p.normal[1]) > 0.5 * d:
                out.append(p)
        return out

    def _listener(self) -> Person | None:
        found = self._listeners()
        return found[0] if found else None

    def scan(self) -> LaserScan:
        """A scan cast on the map from the true pose (``scan_beams`` beams, counter-clockwise from
        -pi): what a perfect laser at the base's centre would measure on this map."""
        n = self.scan_beams or 360
        lo, hi = self.SCAN_RANGE
        x, y, th = self.pose
        angles = -math.pi + (2 * math.pi / n) * np.arange(n)
        steps = np.arange(lo, hi, self.grid.resolution / 2)
        px = x + np.cos(th + angles)[:, None] * steps[None, :]
        py = y + np.sin(th + angles)[:, None] * steps[None, :]
        hit = self.grid.mask_at(self.grid.occupied, px, py, outside=False)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        ranges = np.where(first >= 0, steps[np.maximum(first, 0)], np.inf).astype(np.float32)
        return LaserScan(self.t, -math.pi, 2 * math.pi / n, ranges, lo, hi)

    @staticmethod
    def _answer(p: Person, text: str):
        """The person's answer for the topic of the question (its check, "Did I hear you right:
        you like women with long hair?", is the same topic and gets the same answer)."""
        words = set(re.findall(r"[a-z]+", text.lower()))
        for topic, said in (("marry", {"marry"}), ("favourite colour", {"favourite"}), ("long or short", {"long", "short"}),
                            ("dark or bright", {"dark", "bright"}), ("like her", {"like"})):
            if words & said:
                return p.answers.get(topic)
        return p.answers.get("other")

    def step(self, dt: float = 0.1, n: int = 1):
        for _ in range(n):
            v, w = self.cmd
            x, y, th = self.pose
            if not self.blocked:
                x += v * math.cos(th) * dt
                y += v * math.sin(th) * dt
                th = wrap_angle(th + w * dt)
            self.pose = (x, y, th)
            self.t = round(self.t + dt, 9)
            self.arm.step(dt)
            sx, sy, st = self.start
            c, s = math.cos(-st), math.sin(-st)
            ox, oy = c * (x - sx) - s * (y - sy), s * (x - sx) + c * (y - sy)
            self._odom.append(Odometry(self.t, ox, oy, wrap_angle(th - st), v, w))
            if self.scan_beams:
                self._scans.append(self.scan())


class FakeLocalizer:
    """Stands in for the particle filter (``navigation.localization.ParticleFilter``): the estimate
    is the odometry composed with the initial guess (exact for FakeRobot), with a fixed small
    spread. Scans are counted, not used. The methods it has take the filter's arguments."""

    def __init__(self, spread=(0.01, math.radians(0.5), 1.0)):
        self._spread = spread
        self._origin = (0.0, 0.0, 0.0)
        self._odom = (0.0, 0.0, 0.0)
        self.particles = np.zeros((1, 3))
        self.recovery = False
        self.scans = 0  # scans given to update_scan
        self.recoveries: list[tuple] = []  # poses start_recovery was called with

    def initialise(self, pose, *, sigma_xy: float | None = None, sigma_yaw: float | None = None,
                   n: int | None = None) -> None:
        self._origin = compose(tuple(pose), _inverse(self._odom))

    def start_recovery(self, pose, *, sigma_xy: float = 1.0, sigma_yaw: float = math.radians(60),
                       global_fraction: float = 0.5, n: int | None = None) -> None:
        self.recoveries.append(tuple(pose))

    def predict(self, odom_pose) -> None:
        self._odom = tuple(odom_pose)

    def update_scan(self, scan, *, force: bool = False) -> bool:
        self.scans += 1
        return True

    def update(self, ranges, angles, *, range_max: float, mount_xy=(0.0, 0.0), range_min: float = 0.0,
               force: bool = False) -> bool:
        self.scans += 1
        return True

    def estimate(self) -> tuple[float, float, float]:
        return compose(self._origin, self._odom)

    def spread(self) -> tuple[float, float, float]:
        return self._spread


def _inverse(a):
    from robot_api.geometry import inverse

    return inverse(a)


@dataclass
class Obj:
    """A confirmed object as the robustifier would hand it out."""

    id: int
    type: str
    position: tuple
    approach: tuple | None = None
    identity: str | None = None
    colour: str | None = None
    image: object = None
    identity_votes: dict = field(default_factory=dict)  # name -> summed vote weight (faces)
    confirmed: bool = True  # False: a sighting (FakeTracker's ``sightings``)


class FakeTracker:
    """Stands in for the robustifier (``perception.robustifier.Robustifier``): hands out scripted
    confirmed objects (``objects``), and unconfirmed sightings (``sightings``); ``later``:
    ``(robot time, Obj)`` pairs confirmed from that time of ``clock`` on (a ``FakeRobot``'s
    ``now``). Detections given to ``add`` are kept in ``added``."""

    def __init__(self, objects=(), *, sightings=(), later=(), clock: Callable[[], float] | None = None):
        self.objects = list(objects)
        self.sightings = list(sightings)
        self.later = sorted(later, key=lambda e: e[0])
        self.clock = clock
        self.added: list = []

    def _due(self) -> None:
        while self.later and self.clock is not None and self.later[0][0] <= self.clock() + 1e-9:
            self.objects.append(self.later.pop(0)[1])

    def add(self, det):
        self.added.append(det)

    def tracks(self, kind: str | None = None, *, confirmed_only: bool = False) -> list:
        self._due()
        out = [o for o in self.objects if kind is None or o.type == kind]
        if not confirmed_only:
            out += [o for o in self.sightings if kind is None or o.type == kind]
        return out

    def confirmed(self, kind: str | None = None) -> list:
        return self.tracks(kind, confirmed_only=True)


def services_for(robot, *, tracker=None, localizer=None) -> RobotServices:
    """The robot side's services for a fake robot: its map's costmap and planners, with a
    ``FakeTracker`` (none given: an empty one) and a ``FakeLocalizer`` in place of the filter."""
    s = RobotServices(robot, rng=np.random.default_rng(0), detectors=[], tracker=tracker or FakeTracker())
    s.pf = localizer or FakeLocalizer()
    return s
