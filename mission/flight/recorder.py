"""``FlightRecorder``: a mission, tick by tick, into an MCAP file.

The run loop makes one, sets the tree up with ``recorder.robot`` (a ``RecordingRobot``: the robot
seen through the Robot protocol, every input and command written down as it passes) and the
detectors wrapped by ``recorder.detectors(...)``, and calls ``recorder.tick(n, t)`` after every
tick. What a tick leaves behind:

- ``/tree``: the status and feedback message of every node ticked, captured by a py_trees visitor
  as each node is ticked, so before a composite that ends invalidates its children (py_trees
  #132, #328: after a failure every node shows INVALID); which nodes changed since the last tick.
  ``/tree/structure`` once: every node with its id, name, type, parent and children.
- ``/blackboard``: every write (py_trees' activity stream), one message a tick: key, writer,
  value (detections and tracked objects in full, arrays over ``ARRAY_LIMIT`` elements as shape,
  dtype and checksum), and ``same`` where the value is the one written last (its value then left
  out);
- ``/events``, ``/transcript`` (``foxglove.Log``: events at their level, WARNING for failures and
  recoveries, ERROR for a failed mission), ``/recoveries`` (and each as a WARNING on
  ``/recoveries/log``), ``/cmd_vel`` (each change of
  command), ``/arm`` (its
  commands, and its joints whenever they move),
  ``/pose`` (``foxglove.PoseInFrame``, with the particles' spread beside it; each tick it changed),
  ``/plan`` (each path an
  approach makes), ``/detections`` (per RGB-D pair), ``/objects`` (confirmed objects,
  ``foxglove.SceneUpdate``), ``/faults``; ``/tf`` (``foxglove.FrameTransform``: map to
  base_footprint from the estimate, so that the laser's scans sit where the robot believes it is,
  and once each base_footprint to the laser's frame and to the camera's, their mounts);
- the robot-side inputs: ``/odom`` (each read's samples, to the micrometre, with the odometry's
  ``frame_id`` and ``child_frame_id``: odom and base_footprint), ``/scan`` (a ROS 2
  ``sensor_msgs/msg/LaserScan`` in CDR, frame laser, the exact ranges with +inf and -inf, which
  Foxglove does not draw), ``/scan/exact`` (the same scan as JSON for our tools: in base_footprint,
  its ``pose`` the laser frame's mount, ranges to the millimetre, and the exact scan), ``/heard``;
- ``/map`` (``foxglove.Grid``) once;
- truth only on ``/truth/...`` (the true pose each tick it moved, the true objects once), written from the
  simulator side by the run loop and never read back by the robot-side commands.

Every message is stamped with simulated time (log and publish time, ns); ``/tree`` and ``/inputs``
carry it exactly too (the robot's clock as the tree read it: a rerun compares deadlines with it).
"""

from __future__ import annotations

import base64
import math
import shutil
import zlib
from pathlib import Path

import numpy as np
import orjson
import py_trees
from mcap.writer import CompressionType, Writer

from behaviours import keys
from behaviours.motion import Approach
from mission.flight.schemas import laser_scan_cdr, schema_bytes, schema_encoding

ARRAY_LIMIT = 1024  # arrays with more elements are recorded as shape, dtype and checksum
#: the robot's base frame: the odometry's child frame (``robot_api.messages.Odometry``), where the
#: laser's and the camera's mounts are given
BASE_FRAME = "base_footprint"

#: topic -> schema name
CHANNELS: dict[str, str] = {
    "/tree/structure": "gargamel.TreeStructure",
    "/tree": "gargamel.TreeTick",
    "/blackboard": "gargamel.BlackboardWrites",
    "/events": "foxglove.Log",
    "/transcript": "foxglove.Log",
    "/recoveries": "gargamel.Record",
    "/recoveries/log": "foxglove.Log",
    "/cmd_vel": "gargamel.Record",
    "/arm": "gargamel.Record",
    "/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/plan": "gargamel.Record",
    "/detections": "gargamel.Record",
    "/objects": "foxglove.SceneUpdate",
    "/faults": "gargamel.Record",
    "/odom": "gargamel.Record",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/scan/exact": "gargamel.Scan",
    "/heard": "gargamel.Record",
    "/map": "foxglove.Grid",
    "/meta": "gargamel.Record",
    "/inputs": "gargamel.Record",
    "/truth/pose": "foxglove.PoseInFrame",
    "/truth/objects": "foxglove.SceneUpdate",
}

#: logging's levels as foxglove.Log's (1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL)
LOG_LEVELS = {10: 1, 20: 2, 30: 3, 40: 4, 50: 5}
STATUS_NAMES = {py_trees.common.Status.SUCCESS: "SUCCESS", py_trees.common.Status.FAILURE: "FAILURE",
           py_trees.common.Status.RUNNING: "RUNNING", py_trees.common.Status.INVALID: "INVALID"}
_OBJECT_RGB = {"face": (0.95, 0.8, 0.6), "ring": (0.9, 0.2, 0.2), "cylinder": (0.2, 0.5, 0.9), "coin": (1.0, 0.85, 0.1)}
_COLOURS = {"red": (0.9, 0.1, 0.1), "green": (0.1, 0.7, 0.2), "blue": (0.1, 0.3, 0.9), "yellow": (0.95, 0.85, 0.1),
            "black": (0.1, 0.1, 0.1), "white": (0.95, 0.95, 0.95)}


def jsonable(v, depth: int = 0):
    """A JSON-ready copy of a blackboard value: containers and dataclass-like objects in full,
    numpy scalars as numbers, big arrays summarized."""
    if v is None or isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):  # (numpy's float64 is one too: a plain float for the encoder)
        return float(v) if math.isfinite(v) else str(v)
    if isinstance(v, np.generic):
        return jsonable(v.item(), depth)
    if isinstance(v, np.ndarray):
        if v.size > ARRAY_LIMIT:
            return {"array": list(v.shape), "dtype": str(v.dtype), "crc32": zlib.crc32(np.ascontiguousarray(v).tobytes())}
        return jsonable(v.tolist(), depth)
    if depth > 8:
        return repr(v)
    if isinstance(v, dict):
        return {str(k): jsonable(x, depth + 1) for k, x in v.items()}
    if isinstance(v, (set, frozenset)):
        return sorted((jsonable(x, depth + 1) for x in v), key=repr)
    if isinstance(v, (list, tuple)):
        return [jsonable(x, depth + 1) for x in v]
    fields = getattr(v, "__dataclass_fields__", None)
    if fields is not None:
        return {"_type": type(v).__name__, **{k: jsonable(getattr(v, k), depth + 1) for k in fields}}
    attrs = {k: x for k, x in getattr(v, "__dict__", {}).items() if not k.startswith("_")}
    for k in getattr(type(v), "__slots__", ()):
        if not k.startswith("_") and hasattr(v, k):
            attrs[k] = getattr(v, k)
    for k in ("id", "type", "position", "confirmed", "count", "identity", "colour", "approach"):
        if k not in attrs and hasattr(type(v), k):  # properties of a tracked object
            attrs[k] = getattr(v, k)
    if attrs:
        return {"_type": type(v).__name__, **{k: jsonable(x, depth + 1) for k, x in attrs.items()}}
    return repr(v)


def stamp(t: float) -> dict:
    ns = max(0, int(round(t * 1e9)))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def pose_msg(x: float, y: float, yaw: float, z: float = 0.0) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}}


class TickCapture(py_trees.visitors.VisitorBase):
    """Each node's status and feedback message as it is ticked (before a parent that ends
    invalidates it)."""

    def __init__(self):
        super().__init__(full=False)
        self.ticked: list[tuple] = []

    def initialise(self) -> None:
        self.ticked = []

    def run(self, behaviour) -> None:
        self.ticked.append((behaviour, behaviour.status, behaviour.feedback_message))


class RecordingDetector:
    """A detector whose detections of each pair go on ``/detections``."""

    def __init__(self, detector, recorder: "FlightRecorder", name: str):
        self.detector, self.recorder, self.name = detector, recorder, name

    def detect(self, rgb, depth, pose, *, stamp: float = 0.0, seq: int = 0):
        out = self.detector.detect(rgb, depth, pose, stamp=stamp, seq=seq)
        self.recorder.record("/detections", {"detector": self.name, "stamp": stamp, "seq": seq,
                                             "pose": list(pose), "detections": jsonable(out)})
        self.recorder.inputs["detections"].append([self.name, stamp, seq, [_exact(d) for d in out]])
        return out

    def __getattr__(self, name):  # the wrapped detector's own figures (stats, params)
        return getattr(self.detector, name)


class RecordingArm:
    """The arm seen through the Arm protocol, its commands on ``/arm``."""

    def __init__(self, arm, recorder: "FlightRecorder"):
        self._arm, self._rec = arm, recorder

    def command(self, *, lift=None, extend=None) -> None:
        self._rec.record("/arm", {"command": {"lift": lift, "extend": extend}})
        self._arm.command(lift=lift, extend=extend)

    def state(self):
        st = self._arm.state()
        self._rec.inputs["arm_states"].append(_exact(st))
        return st

    def release_coin(self) -> bool:
        ok = self._arm.release_coin()
        self._rec.record("/arm", {"release_coin": bool(ok)})
        self._rec.inputs["arm_results"].append(bool(ok))
        return ok

    def drop_ring(self) -> bool:
        ok = self._arm.drop_ring()
        self._rec.record("/arm", {"drop_ring": bool(ok)})
        self._rec.inputs["arm_results"].append(bool(ok))
        return ok

    def limits(self):
        return self._arm.limits()


class RecordingRobot:
    """The robot seen through the Robot protocol: odometry, scans and what is heard on their
    channels as the robot side reads them; velocity commands, speech and the arm's commands as it
    gives them."""

    def __init__(self, robot, recorder: "FlightRecorder"):
        self._robot, self._rec = robot, recorder
        self.arm = RecordingArm(robot.arm, recorder)

    def now(self) -> float:
        return self._robot.now()

    def cmd_vel(self, v: float, omega: float) -> None:
        self._rec.command(float(v), float(omega))
        self._robot.cmd_vel(v, omega)

    def read_odometry(self):
        out = self._robot.read_odometry()
        if out:  # one message a read: [stamp, x, y, yaw, v, omega] per sample, exact (a rerun reads them),
            # and the frames (one odometry: the same for every sample)
            self._rec.record("/odom", {"frame_id": out[0].frame_id, "child_frame_id": out[0].child_frame_id,
                                       "samples": [[o.stamp, o.x, o.y, o.yaw, o.v, o.omega] for o in out]})
        return out

    def read_scans(self):
        out = self._robot.read_scans()
        for s in out:
            self._rec.scan(s)
        return out

    def camera_info(self):
        return self._robot.camera_info()

    def set_camera_rate(self, hz: float) -> None:
        self._robot.set_camera_rate(hz)

    def read_images(self):
        return self._robot.read_images()

    def say(self, text: str) -> None:
        self._rec.log("/transcript", "robot", str(text))
        self._robot.say(text)

    def show(self, image) -> None:
        self._rec.log("/transcript", "robot", "[shows a picture]")
        self._robot.show(image)

    def listen(self):
        u = self._robot.listen()
        if u is not None:
            self._rec.record("/heard", {"stamp": u.stamp, "text": u.text})
            self._rec.log("/transcript", "heard", u.text)
        return u

    def static_map(self):
        return self._robot.static_map()

    def gallery(self):
        return self._robot.gallery()

    def initial_pose_guess(self):
        return self._robot.initial_pose_guess()


class FlightRecorder:
    """Writes one mission's recording to ``path`` (MCAP, JSON messages with JSON schemas, and
    ``/scan`` in CDR with its ROS 2 definition; zstd chunks).

    Args:
        path: the file to write.
        robot: the robot the tree would be set up with (``self.robot`` wraps it; its clock stamps
            the messages written between ticks).
        listener: optional, something with ``message(topic, msg)`` (each message as it is
            written; it must not change it), ``tick_done()`` (after each tick's messages) and
            ``closed()``: the live web view (``mission.web.live.LiveView``). It sees the messages,
            it decides nothing.
    """

    def __init__(self, path: str | Path, robot, *, listener=None):
        self.path = Path(path)
        self.listener = listener
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="gargamel-mission flight recorder")
        schema_ids = {name: self._w.register_schema(name=name, encoding=schema_encoding(name)[0],
                                                    data=schema_bytes(name))
                      for name in sorted(set(CHANNELS.values()))}
        self._ch = {topic: self._w.register_channel(topic=topic, message_encoding=schema_encoding(name)[1],
                                                    schema_id=schema_ids[name]) for topic, name in CHANNELS.items()}
        self._seq = 0
        self._clock = robot.now
        self.robot = RecordingRobot(robot, self)
        self.tick_index = 0
        self.counts: dict[str, int] = {t: 0 for t in CHANNELS}
        self._capture = TickCapture()
        self._ids: dict = {}
        self._last_status: dict[int, tuple] = {}
        self._last_value: dict[str, object] = {}
        self._last_raw: dict[str, list | None] = {}
        self._last_cmd: tuple | None = None
        self._last_pose = None
        self._laser_frame = None
        self._last_truth: tuple | None = None
        self._plans: dict[int, int] = {}
        self._events_seen = 0
        self._recoveries_seen = 0
        self._faults_seen = 0
        self._arm_last: dict | None = None
        self.inputs = _no_inputs()
        self._closed = False

    # ------------------------------------------------------------------ writing
    def _write_raw(self, topic: str, data: bytes, t: float) -> None:
        """A message already encoded (CDR), not shown to the listener."""
        ns = max(0, int(round(t * 1e9)))
        self._w.add_message(channel_id=self._ch[topic], log_time=ns, publish_time=ns, sequence=self._seq, data=data)
        self._seq += 1
        self.counts[topic] += 1

    def _write(self, topic: str, msg: dict, t: float | None = None) -> None:
        t = self._clock() if t is None else t
        ns = max(0, int(round(t * 1e9)))
        self._w.add_message(channel_id=self._ch[topic], log_time=ns, publish_time=ns, sequence=self._seq,
                            data=orjson.dumps(msg, option=orjson.OPT_SERIALIZE_NUMPY))
        self._seq += 1
        self.counts[topic] += 1
        if self.listener is not None:
            self.listener.message(topic, msg)

    def record(self, topic: str, payload: dict, t: float | None = None) -> None:
        """A ``gargamel.Record`` message: the tick and time with ``payload``'s fields."""
        t = self._clock() if t is None else t
        self._write(topic, {"tick": self.tick_index, "time": round(t, 6), **jsonable(payload)}, t)

    def log(self, topic: str, name: str, message: str, t: float | None = None, level: int = 2) -> None:
        t = self._clock() if t is None else t
        self._write(topic, {"timestamp": stamp(t), "level": level, "message": message, "name": name, "file": "",
                            "line": 0}, t)

    def command(self, v: float, omega: float) -> None:
        """A velocity command, written when it differs from the last one (a command holds until
        the next)."""
        if (v, omega) != self._last_cmd:
            self._last_cmd = (v, omega)
            self.record("/cmd_vel", {"v": v, "omega": omega})

    def scan(self, s) -> None:
        r = np.asarray(s.ranges, dtype=float)
        angles = np.asarray(s.angles)
        mx, my = s.mount_xy  # the laser frame (s.frame_id) in the base frame
        if self._laser_frame != (s.frame_id, mx, my):  # the laser's mount, for Foxglove to place /scan
            self._laser_frame = (s.frame_id, mx, my)
            self._write("/tf", {"timestamp": stamp(0.0), "parent_frame_id": BASE_FRAME, "child_frame_id": s.frame_id,
                                "translation": {"x": float(mx), "y": float(my), "z": 0.0},
                                "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}, s.stamp)
        # /scan: as ROS 2 has it (CDR), the exact ranges with +inf (no return) and -inf (closer than
        # range_min, REP 117), which Foxglove does not draw
        ts = stamp(s.stamp)
        self._write_raw("/scan", laser_scan_cdr(sec=ts["sec"], nanosec=ts["nsec"], frame_id=s.frame_id,
                                                angle_min=float(angles[0]), angle_max=float(angles[-1]),
                                                angle_increment=float(s.angle_increment), range_min=float(s.range_min),
                                                range_max=float(s.range_max), ranges=s.ranges), s.stamp)
        # /scan/exact (JSON, for our tools): to the millimetre (the laser's noise is about 1 cm). JSON
        # has no infinities, so each is written as a finite range outside the laser's limits: no
        # return (+inf) beyond range_max, too close to measure (-inf, REP 117) as 0, below range_min;
        # NaN as no return. The web view draws neither; ``exact`` keeps the ranges as read.
        outside = np.where(np.isneginf(r), 0.0, float(s.range_max) + 1.0)
        ranges = np.round(np.where(np.isfinite(r), r, outside), 3).tolist()
        self._write("/scan/exact", {"timestamp": ts, "frame_id": BASE_FRAME, "pose": pose_msg(mx, my, 0.0),
                                    "start_angle": float(angles[0]), "end_angle": float(angles[-1]), "ranges": ranges,
                                    "intensities": [], "tick": self.tick_index, "exact": _exact(s)}, s.stamp)

    def detectors(self, detectors, names=("face", "ring", "cylinder", "coin")) -> list:
        return [RecordingDetector(d, self, n) for d, n in zip(detectors, names)]

    # ------------------------------------------------------------------ the start
    def watch_sync(self, sync) -> None:
        """The RGB-D pairs the pairing hands out each tick go into the tick's inputs (a rerun
        replays them without the images)."""
        pop = sync.pop_pairs

        def pop_pairs():
            pairs = pop()
            self.inputs["pairs"] += [[p.stamp, p.rgb.seq, p.rgb.stamp, p.depth.seq, list(p.pose), list(p.depth_pose)]
                                     for p in pairs]
            return pairs

        sync.pop_pairs = pop_pairs

    def start(self, tree: py_trees.trees.BehaviourTree, grid, *, truth_objects=(), faults: str = "none",
              meta: dict | None = None) -> None:
        """The tree's structure, what the robot is told before it starts (``/meta``: the static map
        exactly, the gallery, the camera, the initial guess, the arm's limits, with ``meta``), the
        fault spec (the first ``/faults`` message), the true objects; the tick visitor and the
        blackboard's activity stream switched on."""
        r = self.robot._robot
        self.record("/meta", {**(meta or {}), "grid": _exact(r.static_map()), "camera_info": _exact(r.camera_info()),
                              "initial_guess": list(r.initial_pose_guess()), "arm_limits": r.arm.limits(),
                              "gallery": [_exact(g) for g in r.gallery()]}, 0.0)
        cam = r.camera_info()  # the camera's mount, for Foxglove to place what it saw (x forward, pitched)
        cx, cy, cz = (float(v) for v in cam.mount_xyz)
        half = 0.5 * float(getattr(cam, "mount_pitch", 0.0))
        self._write("/tf", {"timestamp": stamp(0.0), "parent_frame_id": BASE_FRAME, "child_frame_id": cam.frame_id,
                            "translation": {"x": cx, "y": cy, "z": cz},
                            "rotation": {"x": 0.0, "y": math.sin(half), "z": 0.0, "w": math.cos(half)}}, 0.0)
        nodes = []

        def visit(n, parent):
            i = len(self._ids)
            self._ids[n.id] = i
            nodes.append({"id": i, "name": n.name, "type": type(n).__name__,
                          "parent": parent, "children": []})
            for c in n.children:
                nodes[i]["children"].append(visit(c, i))
            return i

        visit(tree.root, None)
        self._write("/tree/structure", {"nodes": nodes}, 0.0)
        self.record("/faults", {"spec": str(faults)}, 0.0)
        tree.visitors.append(self._capture)
        py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=1_000_000)
        occ = np.flipud(np.asarray(grid.data))  # row 0 of the grid is its top (largest y); Foxglove's is y = 0
        cells = np.where(occ > 0, 100, np.where(occ < 0, 50, 0)).astype(np.uint8)
        ox, oy = grid.origin[0], grid.origin[1]
        self._write("/map", {"timestamp": stamp(0.0), "frame_id": "map", "pose": pose_msg(ox, oy, 0.0),
                             "column_count": int(cells.shape[1]),
                             "cell_size": {"x": float(grid.resolution), "y": float(grid.resolution)},
                             "row_stride": int(cells.shape[1]), "cell_stride": 1,
                             "fields": [{"name": "occupied", "offset": 0, "type": 1}],
                             "data": base64.b64encode(cells.tobytes()).decode()}, 0.0)
        if truth_objects:
            self._write("/truth/objects", {"deletions": [], "entities": [
                _entity(f"truth-{i}", o["kind"], o["position"], 0.0, label=o.get("label", o["kind"]))
                for i, o in enumerate(truth_objects)]}, 0.0)

    # ------------------------------------------------------------------ each tick
    def tick(self, t: float, *, true_pose=None, faults=()) -> None:
        """After tree.tick(): the tick's node statuses, blackboard writes, logs, pose, plans,
        objects, new fault injections and (from the simulator side) the true pose."""
        n = self.tick_index
        ticked, changed = [], []
        for node, status, message in self._capture.ticked:
            i = self._ids.get(node.id)
            if i is None:
                continue
            rec = (STATUS_NAMES.get(status, str(status)), message or "")
            ticked.append([i, rec[0], rec[1]])
            if self._last_status.get(i) != rec:
                changed.append(i)
                self._last_status[i] = rec
            if isinstance(node, Approach) and node.path is not None and self._plans.get(i) != id(node.path):
                self._plans[i] = id(node.path)
                self.record("/plan", {"node": i, "name": node.name, "goal": list(node.goal or ()),
                                      "poses": np.round(np.asarray(node.path.poses, dtype=float), 3).tolist()}, t)
        self._write("/tree", {"tick": n, "time": t, "ticked": ticked, "changed": changed}, t)
        if any(self.inputs.values()):
            self._write("/inputs", {"tick": n, "time": t, **self.inputs}, t)
        self.inputs = _no_inputs()
        self._blackboard(t)
        store = py_trees.blackboard.Blackboard.storage
        pose = store.get(keys.POSE)
        if pose is not None and pose != self._last_pose:  # (a pose that stays is not written again)
            self._last_pose = pose
            p = pose_msg(*pose)
            msg = {"timestamp": stamp(t), "frame_id": "map", "pose": p}
            spread = store.get(keys.POSE_SPREAD)
            if spread is not None:  # the particles' spread beside the pose (Foxglove reads the pose)
                msg["spread"] = {"xy": jsonable(spread[0]), "yaw": jsonable(spread[1]), "mode": jsonable(spread[2])}
            self._write("/pose", msg, t)
            self._write("/tf", {"timestamp": stamp(t), "parent_frame_id": "map", "child_frame_id": BASE_FRAME,
                                "translation": p["position"], "rotation": p["orientation"]}, t)
        arm = self.robot._robot.arm.state()  # (the robot's own arm: not one of the tree's reads)
        positions = {k: round(float(v), 4) for k, v in arm.positions.items()}
        if positions != self._arm_last:  # the arm's joints, as the robot senses them, when they move
            self._arm_last = positions
            self.record("/arm", {"state": {"positions": positions, "hook_load": round(float(arm.hook_load), 3),
                                           "coins_left": int(arm.coins_left)}}, t)
        if true_pose is not None and (self._last_truth is None or max(abs(a - b) for a, b in zip(true_pose, self._last_truth)) > 1e-3):
            self._last_truth = tuple(true_pose)
            self._write("/truth/pose", {"timestamp": stamp(t), "frame_id": "map", "pose": pose_msg(*true_pose)}, t)
        for f in list(faults)[self._faults_seen:]:
            self.record("/faults", {"at": f[0], "fault": f[1], "detail": f[2]}, t)
        self._faults_seen = max(self._faults_seen, len(faults))
        self.tick_index += 1
        if self.listener is not None:
            self.listener.tick_done()

    def _blackboard(self, t: float) -> None:
        stream = py_trees.blackboard.Blackboard.activity_stream
        if stream is None:
            return
        writes = (py_trees.blackboard.ActivityType.WRITE.value, py_trees.blackboard.ActivityType.INITIALISED.value)
        objects_changed = False
        out = []
        for item in stream.data:
            if item.activity_type not in writes:
                continue
            msg = {"key": item.key, "writer": item.client_name}
            raw, last = item.current_value, self._last_raw.get(item.key)
            if (isinstance(raw, list) and isinstance(last, list) and len(raw) == len(last)
                    and all(a is b for a, b in zip(raw, last)) and raw):
                msg["same"] = True  # the same objects again (the tracker's snapshots are cached per version)
            else:
                value = jsonable(raw)
                if item.key in self._last_value and self._last_value[item.key] == value:
                    msg["same"] = True
                else:
                    msg["value"] = value
                    self._last_value[item.key] = value
                    objects_changed |= item.key in (keys.FACES, keys.RINGS, keys.CYLINDERS, keys.COINS)
            self._last_raw[item.key] = list(raw) if isinstance(raw, list) else None
            out.append(msg)
            if item.key == keys.EVENTS:
                for e in list(item.current_value)[self._events_seen:]:  # (an Event carries its level)
                    self.log("/events", "robot", e[1], e[0], level=LOG_LEVELS.get(getattr(e, "level", 20), 2))
                self._events_seen = len(item.current_value)
            elif item.key == keys.RECOVERIES:
                for rt, kind, trigger in list(item.current_value)[self._recoveries_seen:]:
                    self.record("/recoveries", {"kind": kind, "trigger": trigger}, rt)
                    self.log("/recoveries/log", "recovery", f"recovery {kind}: {trigger}", rt, level=3)  # WARNING
                self._recoveries_seen = len(item.current_value)
        stream.clear()
        if out:
            self._write("/blackboard", {"tick": self.tick_index, "writes": out}, t)
        if objects_changed:
            self._objects(t)

    def _objects(self, t: float) -> None:
        store = py_trees.blackboard.Blackboard.storage
        entities = []
        for key in (keys.FACES, keys.RINGS, keys.CYLINDERS, keys.COINS):
            for o in store.get(key) or ():
                label = getattr(o, "identity", None) or getattr(o, "colour", None) or ""
                kind = getattr(o, "type", key.rsplit("/", 1)[-1])
                entities.append(_entity(f"{kind}-{o.id}", kind, o.position, t, label=f"{kind} {label}".strip(),
                                        colour=getattr(o, "colour", None)))
        self._write("/objects", {"deletions": [{"timestamp": stamp(t), "type": 1, "id": ""}], "entities": entities}, t)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        py_trees.blackboard.Blackboard.disable_activity_stream()
        self._w.finish()
        self._f.close()
        if self.listener is not None:
            self.listener.closed()


def _entity(eid: str, kind: str, position, t: float, *, label: str, colour: str | None = None) -> dict:
    r, g, b = _COLOURS.get(colour or "", _OBJECT_RGB.get(kind, (0.7, 0.7, 0.7)))
    x, y, z = (float(v) for v in (list(position) + [0.0, 0.0, 0.0])[:3])
    size = {"x": 0.15, "y": 0.15, "z": 0.15}
    prim = {"pose": pose_msg(x, y, 0.0, z), "size": size, "color": {"r": r, "g": g, "b": b, "a": 0.9}}
    text = {"pose": pose_msg(x, y, 0.0, z + 0.2), "billboard": True, "font_size": 14.0, "scale_invariant": True,
            "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0}, "text": label}
    return {"timestamp": stamp(t), "frame_id": "map", "id": eid, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [{"key": "kind", "value": kind}],
            "arrows": [], "cubes": [], "spheres": [prim] if kind != "cylinder" else [],
            "cylinders": [dict(prim, bottom_scale=1.0, top_scale=1.0)] if kind == "cylinder" else [],
            "lines": [], "triangles": [], "texts": [text], "models": []}


def keep_recording(report: dict, record: Path | None, recordings: str | None, name: str) -> None:
    """A failed mission's recording moved into ``recordings`` (its path in the report); a
    successful one's deleted."""
    if record is None or not record.exists():
        return
    if report.get("success"):
        record.unlink()
        report.pop("recording", None)
        return
    dest = Path(recordings) / name
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(record), dest)
    report["recording"] = {**report.get("recording", {}), "file": str(dest)}


def _no_inputs() -> dict:
    return {"arm_states": [], "arm_results": [], "pairs": [], "detections": []}


def _exact(v):
    """A message or detection as exact JSON (arrays as dtype, shape and base64 bytes; floats
    round-trip exactly), for a rerun to rebuild it: see ``mission.flight.rerun.rebuild``. Pictures
    (uint8 arrays over ``ARRAY_LIMIT`` elements: the face crops a detection carries, which the tree
    only shows, never decides by) are kept as their shape: a rerun gets blank ones."""
    if isinstance(v, np.ndarray):
        a = np.ascontiguousarray(v)
        if a.size > ARRAY_LIMIT and a.dtype == np.uint8:  # a picture (a face's crop): its size only
            return {"__array__": None, "dtype": str(a.dtype), "shape": list(a.shape)}
        return {"__array__": base64.b64encode(a.tobytes()).decode(), "dtype": str(a.dtype), "shape": list(a.shape)}
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float):
        return float(v) if math.isfinite(v) else {"__float__": repr(float(v))}
    if isinstance(v, dict):
        return {str(k): _exact(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return {"__tuple__": [_exact(x) for x in v]}
    if isinstance(v, list):
        return [_exact(x) for x in v]
    fields = getattr(v, "__dataclass_fields__", None)
    if fields is not None:
        return {"__type__": type(v).__name__, **{k: _exact(getattr(v, k)) for k in fields}}
    return v
