"""``mission replay FILE --rerun``: the tree and the robot-side services run again from a recording's
robot-side inputs, with no simulator (pybullet is never imported), checking tick by tick that they
make the same decisions: each node's status and message, every blackboard write, every velocity
command. How a user tests a change of the tree against a real run.

The recording holds what the robot side was told before it started (``/meta``: the static map,
the gallery, the camera, the initial guess, the arm's limits, the seed) and, per tick, what it
read: odometry (``/odom``), scans (``/scan``, exact), what it heard (``/heard``), the arm's states
and results, and the RGB-D pairs the pairing handed out with the detectors' detections of each
(``/inputs``). ``ReplayRobot`` answers the Robot protocol from these; the pairs and detections
stand in for the camera and the detectors, whose images are not recorded; the robustifier, the
particle filter, the costmap, the planners and the tree itself run for real. The face crops the
detections carry are recorded by their size only (the tree shows the best one to Gargamel and
decides nothing by its pixels): the rerun's are blank, and their checksums are not compared.
"""

from __future__ import annotations

import base64
from collections import defaultdict, deque

import numpy as np
import py_trees

from mission.flight.reading import Recording
from robot_api import messages


def rebuild(v):
    """The inverse of the recorder's ``_exact``."""
    if isinstance(v, list):
        return [rebuild(x) for x in v]
    if not isinstance(v, dict):
        return v
    if "__array__" in v:
        if v["__array__"] is None:  # a picture recorded by its size: blank
            return np.zeros(v["shape"], dtype=v["dtype"])
        return np.frombuffer(base64.b64decode(v["__array__"]), dtype=v["dtype"]).reshape(v["shape"]).copy()
    if "__tuple__" in v:
        return tuple(rebuild(x) for x in v["__tuple__"])
    if "__float__" in v:
        return float(v["__float__"])
    fields = {k: rebuild(x) for k, x in v.items() if k != "__type__"}
    if "__type__" in v:
        if v["__type__"] == "OccupancyGrid":
            from navigation.grid import OccupancyGrid

            return OccupancyGrid(**fields)
        return getattr(messages, v["__type__"])(**fields)
    return fields


class ReplayArm:
    def __init__(self, robot: "ReplayRobot", limits: dict):
        self._robot, self._limits = robot, {k: tuple(x) for k, x in limits.items()}
        self.commands: list = []

    def command(self, *, lift=None, extend=None) -> None:
        self.commands.append((lift, extend))

    def state(self):
        q = self._robot.tick_inputs["arm_states"]
        if not q:
            raise Divergence("the tree read the arm's state more often than in the recording")
        return rebuild(q.popleft())

    def _result(self, what: str) -> bool:
        q = self._robot.tick_inputs["arm_results"]
        if not q:
            raise Divergence(f"the tree called {what} where the recording has no such call")
        return bool(q.popleft())

    def release_coin(self) -> bool:
        return self._result("release_coin")

    def drop_ring(self) -> bool:
        return self._result("drop_ring")

    def limits(self):
        return dict(self._limits)


class Divergence(RuntimeError):
    """The rerun asked for an input the recording does not have: its decisions differ."""


class _Img:
    __slots__ = ("stamp", "seq", "data")

    def __init__(self, stamp, seq):
        self.stamp, self.seq, self.data = stamp, seq, None


class _Pair:
    __slots__ = ("stamp", "rgb", "depth", "pose", "depth_pose")

    def __init__(self, row):
        stamp, rgb_seq, rgb_stamp, depth_seq, pose, depth_pose = row
        self.stamp, self.pose, self.depth_pose = stamp, tuple(pose), tuple(depth_pose)
        self.rgb, self.depth = _Img(rgb_stamp, rgb_seq), _Img(stamp, depth_seq)


class ReplaySync:
    """The RGB-D pairing replayed: each tick the pairs it handed out then (no images)."""

    def __init__(self, robot: "ReplayRobot", params=None):
        self._robot = robot
        self.params = params
        self.shape = None
        self.dropped: dict[str, int] = defaultdict(int)
        self.drops: list = []

    def add(self, image) -> None:
        pass

    def add_pose(self, stamp, pose) -> None:
        pass

    def pop_pairs(self) -> list:
        rows = self._robot.tick_inputs["pairs"]
        out = [_Pair(r) for r in rows]
        rows.clear()
        return out

    def drop(self, reason: str, stamp: float, detail: str = "") -> None:
        self.dropped[reason] += 1
        self.drops.append((stamp, reason, detail))

    def stats(self) -> dict:
        return {"dropped": dict(self.dropped)}


class ReplayDetector:
    """A detector that gives, for each pair, the detections recorded for it."""

    def __init__(self, robot: "ReplayRobot", name: str):
        self._robot, self.name = robot, name

    def detect(self, rgb, depth, pose, *, stamp: float = 0.0, seq: int = 0):
        q = self._robot.tick_inputs["detections"]
        for i, (name, st, sq, dets) in enumerate(q):
            if name == self.name and sq == seq and abs(st - stamp) < 1e-9:
                del q[i]
                return [rebuild(d) for d in dets]
        raise Divergence(f"{self.name} detector asked about pair {seq} at {stamp:.3f} s: not in the recording")


class ReplayRobot:
    """The Robot protocol answered from a recording, tick by tick (``at(tick)``)."""

    def __init__(self, rec: Recording):
        self.rec = rec
        meta = rec.meta
        self._grid = rebuild(meta["grid"])
        self._camera = rebuild(meta["camera_info"])
        self._gallery = [rebuild(g) for g in meta["gallery"]]
        self._guess = tuple(meta["initial_guess"])
        self.arm = ReplayArm(self, meta["arm_limits"])
        self._t = rec.times[0]
        self.tick_inputs: dict = {}
        self.commands: list = []
        self._odom = defaultdict(list)
        for m in rec.messages["/odom"]:
            frames = {k: m[k] for k in ("frame_id", "child_frame_id") if k in m}  # (older recordings: the defaults)
            self._odom[m["tick"]].append([messages.Odometry(*s, **frames) for s in m["samples"]])
        self._scans = defaultdict(list)
        for m in rec.messages["/scan"]:
            self._scans[m["tick"]].append(rebuild(m["exact"]))
        self._heard = defaultdict(list)
        for m in rec.messages["/heard"]:
            self._heard[m["tick"]].append(messages.Utterance(m["stamp"], m["text"]))
        self._inputs = {m["tick"]: m for m in rec.messages["/inputs"]}

    def at(self, tick: int) -> None:
        self._t = self.rec.times[tick]
        m = self._inputs.get(tick, {})
        self.tick_inputs = {k: deque(m.get(k, [])) for k in ("arm_states", "arm_results", "detections")}
        self.tick_inputs["pairs"] = list(m.get("pairs", []))
        self._odom_q = deque(self._odom.get(tick, []))
        self._scan_q = list(self._scans.get(tick, []))
        self._heard_q = deque(self._heard.get(tick, []))

    def now(self) -> float:
        return self._t

    def cmd_vel(self, v: float, omega: float) -> None:
        self.commands.append((float(v), float(omega)))

    def read_odometry(self):
        return self._odom_q.popleft() if self._odom_q else []

    def read_scans(self):
        out, self._scan_q = self._scan_q, []
        return out

    def camera_info(self):
        return self._camera

    def set_camera_rate(self, hz: float) -> None:
        pass

    def read_images(self):
        return []

    def say(self, text: str) -> None:
        pass

    def show(self, image) -> None:
        pass

    def listen(self):
        return self._heard_q.popleft() if self._heard_q else None

    def static_map(self):
        return self._grid

    def gallery(self):
        return self._gallery

    def initial_pose_guess(self):
        return self._guess


def rerun(rec: Recording, *, progress=None) -> dict:
    """Run the tree again on the recording's inputs; the first tick where its decisions differ
    (``{"tick", "time", "what"}``) or None in ``"divergence"``, with the ticks compared."""
    from behaviours import keys
    from behaviours.services import RobotServices
    from mission.flight.recorder import STATUS_NAMES, TickCapture, jsonable
    from mission.tree import create_root, init_blackboard
    from perception.robustifier import Robustifier

    meta = rec.meta
    robot = ReplayRobot(rec)
    names = ("face", "ring", "cylinder", "coin")
    from behaviours.params import RobotParams

    robot_params = RobotParams()  # the mission's own, as run_mission takes them; --params recorded its
    if meta.get("params") is not None:
        from mission.params import from_dict

        robot_params = from_dict(meta["params"], source="the recording's parameters").robot
    services = RobotServices(robot, rng=np.random.default_rng(np.random.SeedSequence([int(meta["seed"]), 1])),
                             detectors=[ReplayDetector(robot, n) for n in names],
                             tracker=Robustifier(robot_params.perception.robustifier),
                             robot_params=robot_params)
    services.sync = ReplaySync(robot)
    init_blackboard()
    root = create_root(time_budget=meta["time_budget"], mission=meta.get("mission"))
    tree = py_trees.trees.BehaviourTree(root)
    capture = TickCapture()
    tree.visitors.append(capture)
    tree.setup(timeout=15.0, robot=robot, services=services)
    ids, order = {}, []

    def visit(n):
        ids[n.id] = len(order)
        order.append(n)
        for c in n.children:
            visit(c)

    visit(root)
    if [n.name for n in order] != [n["name"] for n in rec.nodes]:
        return {"divergence": {"tick": 0, "time": rec.times[0], "what": "the tree differs from the recorded one"},
                "ticks": 0}
    py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=1_000_000)
    stream = py_trees.blackboard.Blackboard.activity_stream
    writes_t = (py_trees.blackboard.ActivityType.WRITE.value, py_trees.blackboard.ActivityType.INITIALISED.value)
    recorded_value: dict = {}
    cmd_last = None
    cmd_changes = defaultdict(list)
    for m in rec.messages["/cmd_vel"]:
        cmd_changes[m["tick"]].append((m["v"], m["omega"]))
    try:
        for i, m in enumerate(rec.ticks):
            robot.at(i)
            try:
                tree.tick()
            except Divergence as exc:
                return {"divergence": {"tick": i, "time": m["time"], "what": str(exc)}, "ticks": i}
            ticked = [[ids[n.id], STATUS_NAMES.get(s, str(s)), msg or ""] for n, s, msg in capture.ticked if n.id in ids]
            if ticked != m["ticked"]:
                for x, y in zip(ticked + [None] * len(m["ticked"]), m["ticked"] + [None] * len(ticked)):
                    if x != y:
                        node = order[(x or y)[0]].name
                        return {"divergence": {"tick": i, "time": m["time"],
                                               "what": f"node {node!r}: rerun {_st(x)}, recorded {_st(y)}"}, "ticks": i}
            got = []
            for item in stream.data:
                if item.activity_type in writes_t:
                    got.append((item.key, item.client_name, _no_picture(jsonable(item.current_value))))
            stream.clear()
            want = []
            for w in rec.writes[i]:
                if not w.get("same"):
                    recorded_value[w["key"]] = w.get("value")
                want.append((w["key"], w["writer"], _no_picture(recorded_value.get(w["key"]))))
            if got != want:
                for x, y in zip(got + [None] * len(want), want + [None] * len(got)):
                    if x != y:
                        key = (x or y)[0]
                        return {"divergence": {"tick": i, "time": m["time"],
                                               "what": f"blackboard {key}: rerun {_bb(x)}, recorded {_bb(y)}"},
                                "ticks": i}
            changes = []
            for c in robot.commands:
                if c != cmd_last:
                    changes.append(c)
                    cmd_last = c
            robot.commands.clear()
            if [tuple(c) for c in changes] != [tuple(c) for c in cmd_changes.get(i, [])]:
                return {"divergence": {"tick": i, "time": m["time"],
                                       "what": f"velocity commands: rerun {changes}, recorded {cmd_changes.get(i, [])}"},
                        "ticks": i}
            if progress is not None:
                progress(i, len(rec.ticks))
        outcome = py_trees.blackboard.Blackboard.storage.get(keys.OUTCOME)
    finally:
        py_trees.blackboard.Blackboard.disable_activity_stream()
    return {"divergence": None, "ticks": len(rec.ticks), "outcome": list(outcome) if outcome else None}


def _no_picture(v):
    """A blackboard value without the checksums of its pictures (a rerun's pictures are blank)."""
    if isinstance(v, list):
        return [_no_picture(x) for x in v]
    if isinstance(v, dict):
        if "array" in v and v.get("dtype") == "uint8" and "crc32" in v:
            return {k: x for k, x in v.items() if k != "crc32"}
        return {k: _no_picture(x) for k, x in v.items()}
    return v


def _st(x) -> str:
    return "not ticked" if x is None else x[1] + (f" ({x[2]})" if x[2] else "")


def _bb(x) -> str:
    if x is None:
        return "no write"
    text = str(x[2])
    return f"by {x[1]}: " + (text if len(text) <= 80 else text[:77] + "...")

