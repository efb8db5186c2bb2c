"""Test doubles of the Robot protocol and of the robot side's localization and tracker.

``FakeRobot`` is a kinematic unicycle on a small occupancy grid with a clock the test advances;
its odometry is exact, it has no camera frames or scans (perception is faked by ``FakeTracker``),
its arm moves joints toward their targets at a fixed speed, and people answer from a script when
the robot stands in front of them.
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
from robot_api.messages import ArmState, CameraInfo, GalleryEntry, Odometry, Utterance
from robot_api.geometry import wrap_angle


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

    def limits(self):
        return {"arm_lift": (0.15, 0.6), "arm_extend": (0.0, 0.25)}

    def command(self, *, lift=None, extend=None):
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
            self.load = 0.49
        # a ring on the tine, reaching out to where rings hang, lowered through that height: the
        # peg takes it back
        elif h is not None and self.pegs and self.load and 0.22 <= self.pos["arm_extend"] <= 0.26 and \
                self.pos["arm_lift"] <= h + 0.03 < before:
            self.load = 0.0
            self.hung += 1

    def state(self):
        return ArmState(self.robot.t, dict(self.pos), {k: 0.0 for k in self.pos}, self.load, self.coins)

    def drop_ring(self):
        had = self.load > 0
        self.load = 0.0
        self.dropped += had
        return had

    def release_coin(self):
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
    #: (x, y, yaw) of the robot -> whether she hears it there; None: within 1 m and 60 degrees of her normal
    hears: Callable | None = None


class FakeRobot:
    """Implements robot_api.protocol.Robot for tests."""

    def __init__(self, pose=(1.0, 1.0, 0.0), grid: OccupancyGrid | None = None, gallery=(), people=()):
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
        self.blocked = False  # when True the base does not move (stuck against something)

    # ---- protocol
    def now(self):
        return self.t

    def cmd_vel(self, v, omega):
        self.cmd = (float(v), float(omega))
        self.cmds.append(self.cmd)

    def read_odometry(self):
        out, self._odom = self._odom, []
        return out

    def read_scans(self):
        return []

    def camera_info(self):
        return CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.1, 0.0, 0.35))

    def set_camera_rate(self, hz):
        self.camera_rate = hz

    def read_images(self):
        return []

    def say(self, text):
        self.said.append(text)
        p = self._listener()
        if p is not None:
            ans = self._answer(p, text)
            if ans is not None:
                self._heard.append(Utterance(self.t + 1.0, ans))

    def show(self, image):
        self.shown.append(image)

    def listen(self):
        if self._heard and self._heard[0].stamp <= self.t + 1e-9:
            return self._heard.pop(0)
        return None

    def static_map(self):
        return self.grid

    def gallery(self):
        return self._gallery

    def initial_pose_guess(self):
        return self.start

    # ---- test side
    def _listener(self):
        x, y, yaw = self.pose
        for p in self.people:
            dx, dy = x - p.face_xy[0], y - p.face_xy[1]
            d = math.hypot(dx, dy)
            if p.hears is not None:
                if p.hears(self.pose):
                    return p
            elif d <= 1.0 and (dx * p.normal[0] + dy * p.normal[1]) > 0.5 * d:
                return p
        return None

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


class FakeLocalizer:
    """Stands in for the particle filter: the estimate is the odometry composed with the
    initial guess (exact for FakeRobot), with a fixed small spread."""

    def __init__(self, spread=(0.01, math.radians(0.5), 1.0)):
        self._spread = spread
        self._origin = (0.0, 0.0, 0.0)
        self._odom = (0.0, 0.0, 0.0)
        self.particles = np.zeros((1, 3))

    def initialise(self, pose, **kw):
        self._origin = tuple(pose)

    def predict(self, odom_pose):
        self._odom = tuple(odom_pose)

    def update(self, *a, **kw):
        return True

    def estimate(self):
        from robot_api.geometry import compose

        return compose(self._origin, self._odom)

    def spread(self):
        return self._spread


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


class FakeTracker:
    def __init__(self, objects=()):
        self.objects = list(objects)

    def add(self, detection):
        pass

    def confirmed(self, kind):
        return [o for o in self.objects if o.type == kind]


def services_for(robot, *, tracker=None, localizer=None) -> RobotServices:
    s = RobotServices(robot, rng=np.random.default_rng(0), detectors=[], tracker=tracker or FakeTracker())
    s.pf = localizer or FakeLocalizer()
    return s


def fresh_blackboard():
    from mission.tree import init_blackboard

    init_blackboard()
    client = py_trees.blackboard.Client(name="test")
    from behaviours import keys

    for k in keys.ALL:
        client.register_key(key=k, access=py_trees.common.Access.WRITE)
    return client


def drive(bb, behaviour, robot, n, on_tick=None, *, done=None, dt=0.1):
    """Tick a behaviour with the fake robot's pose on the blackboard, stepping the robot after
    each tick, for at most ``n`` ticks; stops once ``done(status)`` holds (by default: the status
    is no longer RUNNING). ``on_tick(i)`` runs after each tick that did not stop. Returns the
    statuses."""
    from behaviours import keys

    done = done or (lambda st: st != py_trees.common.Status.RUNNING)
    out = []
    for i in range(n):
        bb.set(keys.POSE, robot.pose)
        behaviour.tick_once()
        out.append(behaviour.status)
        if done(behaviour.status):
            break
        if on_tick:
            on_tick(i)
        robot.step(dt)
    return out


def tick(behaviour, robot, n=1, dt=0.1):
    """Tick a behaviour (or tree root) n times, stepping the fake robot after each tick; returns
    the statuses."""
    statuses = []
    for _ in range(n):
        behaviour.tick_once()
        statuses.append(behaviour.status)
        robot.step(dt)
    return statuses
