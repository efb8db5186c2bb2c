"""A flight recording as a ROS 2 bag (``mission export FILE.mcap --rosbag2 DIR``).

The robot side's data as ROS 2 messages (CDR), written with ``rosbags`` (pure Python, no ROS
installation) into a rosbag2 directory: MCAP storage and ``metadata.yaml`` (bag format version 9,
as ROS 2 Jazzy's rosbag2 writes it). The message definitions are those of rosbags' typestore for
ROS 2 Jazzy (``Stores.ROS2_JAZZY``, :data:`DISTRO`), with Nav2's ``nav2_msgs/msg/BehaviorTreeLog``
and ``BehaviorTreeStatusChange`` registered from their ``.msg`` text (:data:`NAV2_MSGS`).

What becomes what (one bag message for each recorded unit, stamped with its simulated time):

======================= =============================================== ===========================
topic                   type                                            from (one message each)
======================= =============================================== ===========================
/clock                  rosgraph_msgs/msg/Clock                         ``/tree`` tick
/scan                   sensor_msgs/msg/LaserScan (frame ``laser``)     ``/scan`` message, the
                                                                        exact ranges (+inf no
                                                                        return, -inf below
                                                                        range_min: REP 117)
/odom                   nav_msgs/msg/Odometry (odom -> base_footprint)  ``/odom`` sample
/tf                     tf2_msgs/msg/TFMessage: map -> odom (the        ``/odom`` sample
                        estimate as of then, composed with odometry),
                        odom -> base_footprint
/tf_static              base_footprint -> laser, base_footprint ->      once (latched)
                        camera
/map                    nav_msgs/msg/OccupancyGrid (-1/0/100)           ``/meta``'s exact map, once
                                                                        (latched)
/pose                   geometry_msgs/msg/PoseWithCovarianceStamped     ``/pose`` message
/cmd_vel                geometry_msgs/msg/Twist                         ``/cmd_vel`` message
/plan                   nav_msgs/msg/Path                               ``/plan`` message
/objects                visualization_msgs/msg/MarkerArray              ``/objects`` message
/rosout                 rcl_interfaces/msg/Log                          ``/events``,
                                                                        ``/recoveries/log`` and
                                                                        ``/transcript`` message
/behavior_tree_log      nav2_msgs/msg/BehaviorTreeLog                   ``/tree`` tick with a
                                                                        status change
/truth/pose             geometry_msgs/msg/PoseStamped                   ``/truth/pose`` message
/truth/objects          visualization_msgs/msg/MarkerArray              ``/truth/objects`` message
======================= =============================================== ===========================
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

DISTRO = "jazzy"  #: the ROS 2 distribution whose message definitions the bag carries
BAG_VERSION = 9  #: rosbag2's metadata version (Jazzy's)

#: Nav2's definitions (navigation2, ``nav2_msgs/msg/*.msg``, without the ``uid`` that later
#: releases added to BehaviorTreeStatusChange), registered with the typestore from this text
NAV2_MSGS = {
    "nav2_msgs/msg/BehaviorTreeStatusChange": (
        "builtin_interfaces/Time timestamp  # internal behavior tree event timestamp. Typically this is wall clock time\n"
        "string node_name\n"
        "string previous_status              # IDLE, RUNNING, SUCCESS or FAILURE\n"
        "string current_status               # IDLE, RUNNING, SUCCESS or FAILURE\n"),
    "nav2_msgs/msg/BehaviorTreeLog": (
        "builtin_interfaces/Time timestamp    # ROS time that this log message was sent.\n"
        "BehaviorTreeStatusChange[] event_log\n"),
}

#: topic -> message type, in the order the bag's connections are made
TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/odom": "nav_msgs/msg/Odometry",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/plan": "nav_msgs/msg/Path",
    "/objects": "visualization_msgs/msg/MarkerArray",
    "/rosout": "rcl_interfaces/msg/Log",
    "/behavior_tree_log": "nav2_msgs/msg/BehaviorTreeLog",
    "/truth/pose": "geometry_msgs/msg/PoseStamped",
    "/truth/objects": "visualization_msgs/msg/MarkerArray",
}
LATCHED = ("/tf_static", "/map")  # transient_local, depth 1 (as map_server and tf2's static broadcaster offer)

#: py_trees' statuses as Nav2's BT log names them (a node not yet ticked, or invalidated, is IDLE)
BT_STATUS = {"SUCCESS": "SUCCESS", "FAILURE": "FAILURE", "RUNNING": "RUNNING", "INVALID": "IDLE"}
#: foxglove.Log levels (1 DEBUG .. 5 FATAL) as rcl_interfaces/msg/Log's (10 .. 50)
ROS_LEVEL = {0: 20, 1: 10, 2: 20, 3: 30, 4: 40, 5: 50}

MAP_FRAME, ODOM_FRAME, BASE_FRAME = "map", "odom", "base_footprint"


class ExportError(ValueError):
    """A bad argument or input (one line, naming it)."""


def typestore():
    """rosbags' typestore for :data:`DISTRO` with Nav2's BT log messages registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in NAV2_MSGS.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


_NUMPY = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "octet": np.uint8, "uint8": np.uint8,
          "int8": np.int8, "uint16": np.uint16, "int16": np.int16, "uint32": np.uint32, "int32": np.int32,
          "uint64": np.uint64, "int64": np.int64, "float32": np.float32, "float64": np.float64}


class Builder:
    """Messages of a typestore from keyword fields (nested ones as dicts); fields not given take
    their zero value (numbers 0, strings empty, sequences empty)."""

    def __init__(self, ts):
        self.ts = ts

    def __call__(self, typename: str, **kw):
        from rosbags.typesys.base import Nodetype

        _consts, fields = self.ts.fielddefs[typename]
        args = {}
        for fname, (ntype, detail) in fields:
            given = kw.pop(fname, None)
            if ntype == Nodetype.BASE:
                base = detail[0]
                if given is not None:
                    args[fname] = given
                else:
                    args[fname] = "" if base in ("string", "wstring") else False if base == "bool" else \
                        0.0 if base.startswith("float") else 0
            elif ntype == Nodetype.NAME:
                args[fname] = given if given is not None and not isinstance(given, dict) else \
                    self(detail, **(given or {}))
            else:  # an array (fixed size) or a sequence
                (etype, edetail), size = detail
                numeric = etype == Nodetype.BASE and edetail[0] in _NUMPY
                if given is None:
                    n = size if ntype == Nodetype.ARRAY else 0
                    if numeric:
                        args[fname] = np.zeros(n, dtype=_NUMPY[edetail[0]])
                    elif etype == Nodetype.BASE:
                        args[fname] = [""] * n
                    else:
                        args[fname] = [self(edetail) for _ in range(n)]
                elif numeric:
                    args[fname] = np.asarray(given, dtype=_NUMPY[edetail[0]])
                else:
                    args[fname] = [self(edetail, **g) if isinstance(g, dict) else g for g in given]
        if kw:
            raise TypeError(f"{typename}: no field(s) {sorted(kw)}")
        return self.ts.types[typename](**args)


def _time(t: float) -> dict:
    ns = max(0, int(round(t * 1e9)))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _quat(yaw: float, pitch: float = 0.0) -> dict:
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    return {"x": -sy * sp, "y": cy * sp, "z": sy * cp, "w": cy * cp}


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)}, "orientation": _quat(yaw)}


def _compose(a, b):
    """Pose ``a`` then ``b`` (2-D: x, y, yaw)."""
    ax, ay, ath = a
    bx, by, bth = b
    c, s = math.cos(ath), math.sin(ath)
    return (ax + c * bx - s * by, ay + s * bx + c * by, math.atan2(math.sin(ath + bth), math.cos(ath + bth)))


def _inverse(a):
    x, y, th = a
    c, s = math.cos(th), math.sin(th)
    return (-c * x - s * y, s * x - c * y, -th)


def _yaw(q: dict) -> float:
    return math.atan2(2 * (q["w"] * q["z"] + q["x"] * q["y"]), 1 - 2 * (q["y"] ** 2 + q["z"] ** 2))


def _stamp_s(ts: dict) -> float:
    return ts["sec"] + ts["nsec"] * 1e-9


def read_recording(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """Every channel of a flight recording: topic -> [(log time ns, message)]."""
    from mcap.reader import make_reader

    out: dict[str, list] = {}
    try:
        with open(path, "rb") as f:
            for _s, channel, m in make_reader(f).iter_messages():
                if channel.message_encoding == "json":  # (the CDR /scan has its exact twin /scan/exact)
                    out.setdefault(channel.topic, []).append((m.log_time, json.loads(m.data)))
    except Exception as exc:  # noqa: BLE001 - whatever a damaged or foreign file raises: one line
        first = str(exc).splitlines()[0] if str(exc) else "unreadable"
        raise ExportError(f"{path}: not a flight recording (MCAP): {type(exc).__name__}: {first}") from None
    if not out.get("/tree") or not out.get("/tree/structure") or not out.get("/meta"):
        raise ExportError(f"{path}: not a flight recording: no /tree, /tree/structure or /meta channel")
    return out


def bag_messages(rec: dict[str, list[tuple[int, dict]]], build: Builder):
    """The bag's messages: (topic, log time ns, message object), topic by topic."""
    from mission.flight.rerun import rebuild

    meta = rec["/meta"][0][1]
    # ---- /clock: each tick
    for ns, m in rec["/tree"]:
        yield "/clock", ns, build("rosgraph_msgs/msg/Clock", clock=_time(m["time"]))
    # ---- /tf_static: the laser's and the camera's mounts on the base
    scans = rec.get("/scan/exact") or [(ns, m) for ns, m in rec.get("/scan", []) if isinstance(m, dict)]
    statics = []
    if scans:
        s0 = rebuild(scans[0][1]["exact"])
        statics.append({"header": {"stamp": _time(0.0), "frame_id": BASE_FRAME}, "child_frame_id": s0.frame_id,
                        "transform": {"translation": {"x": float(s0.mount_xy[0]), "y": float(s0.mount_xy[1])},
                                      "rotation": _quat(0.0)}})
    cam = rebuild(meta["camera_info"]) if meta.get("camera_info") else None
    if cam is not None:
        cx, cy, cz = cam.mount_xyz
        statics.append({"header": {"stamp": _time(0.0), "frame_id": BASE_FRAME}, "child_frame_id": cam.frame_id,
                        "transform": {"translation": {"x": float(cx), "y": float(cy), "z": float(cz)},
                                      "rotation": _quat(0.0, float(cam.mount_pitch))}})
    yield "/tf_static", 0, build("tf2_msgs/msg/TFMessage", transforms=statics)
    # ---- /map: the exact static map (row 0 of ours is the top; ROS's is the origin's row)
    grid = rebuild(meta["grid"])
    occ = np.flipud(np.asarray(grid.data))
    cells = np.where(occ > 0, 100, np.where(occ < 0, -1, 0)).astype(np.int8)
    ox, oy = float(grid.origin[0]), float(grid.origin[1])
    oyaw = float(grid.origin[2]) if len(grid.origin) > 2 else 0.0
    yield "/map", 0, build("nav_msgs/msg/OccupancyGrid", header={"stamp": _time(0.0), "frame_id": MAP_FRAME},
                           info={"map_load_time": _time(0.0), "resolution": float(grid.resolution),
                                 "width": int(cells.shape[1]), "height": int(cells.shape[0]),
                                 "origin": _pose(ox, oy, oyaw)},
                           data=cells.ravel())
    # ---- /odom and /tf: each odometry sample; map -> odom from the estimate as of then
    samples = [s for _ns0, m in rec.get("/odom", []) for s in m["samples"]]
    frames = rec["/odom"][0][1] if rec.get("/odom") else {"frame_id": ODOM_FRAME, "child_frame_id": BASE_FRAME}
    odom_frame, base_frame = frames["frame_id"], frames["child_frame_id"]
    stamps = np.array([s[0] for s in samples])
    estimates = []  # (time, map -> odom)
    for _ns0, m in rec.get("/tf", []):
        if m["parent_frame_id"] != MAP_FRAME:  # (the laser's mount: /tf_static)
            continue
        t = _stamp_s(m["timestamp"])
        i = int(np.searchsorted(stamps, t + 1e-9, side="right")) - 1
        odom_pose = tuple(samples[i][1:4]) if i >= 0 else (0.0, 0.0, 0.0)
        est = (m["translation"]["x"], m["translation"]["y"], _yaw(m["rotation"]))
        estimates.append((t, _compose(est, _inverse(odom_pose))))
    e = -1
    for s in samples:
        t, x, y, yaw, v, omega = s
        while e + 1 < len(estimates) and estimates[e + 1][0] <= t + 1e-9:
            e += 1
        header = {"stamp": _time(t), "frame_id": odom_frame}
        yield "/odom", _ns(t), build("nav_msgs/msg/Odometry", header=header, child_frame_id=base_frame,
                                     pose={"pose": _pose(x, y, yaw)},
                                     twist={"twist": {"linear": {"x": float(v)}, "angular": {"z": float(omega)}}})
        tfs = []
        if e >= 0:
            mx, my, myaw = estimates[e][1]
            tfs.append({"header": {"stamp": _time(t), "frame_id": MAP_FRAME}, "child_frame_id": odom_frame,
                        "transform": {"translation": {"x": mx, "y": my}, "rotation": _quat(myaw)}})
        tfs.append({"header": header, "child_frame_id": base_frame,
                    "transform": {"translation": {"x": float(x), "y": float(y)}, "rotation": _quat(yaw)}})
        yield "/tf", _ns(t), build("tf2_msgs/msg/TFMessage", transforms=tfs)
    # ---- /scan: the exact ranges
    for ns, m in scans:
        s = rebuild(m["exact"])
        ranges = np.asarray(s.ranges, dtype=np.float32)
        yield "/scan", ns, build("sensor_msgs/msg/LaserScan", header={"stamp": _time(s.stamp), "frame_id": s.frame_id},
                                 angle_min=float(s.angle_min),
                                 angle_max=float(s.angle_min + s.angle_increment * (len(ranges) - 1)),
                                 angle_increment=float(s.angle_increment), range_min=float(s.range_min),
                                 range_max=float(s.range_max), ranges=ranges)
    # ---- /pose: the estimate, with the particles' spread as its covariance
    for ns, m in rec.get("/pose", []):
        p = m["pose"]
        cov = np.zeros(36)
        spread = m.get("spread") or {}
        if isinstance(spread.get("xy"), (int, float)) and isinstance(spread.get("yaw"), (int, float)):
            cov[0] = cov[7] = float(spread["xy"]) ** 2
            cov[35] = float(spread["yaw"]) ** 2
        yield "/pose", ns, build("geometry_msgs/msg/PoseWithCovarianceStamped",
                                 header={"stamp": _time(_stamp_s(m["timestamp"])), "frame_id": m["frame_id"]},
                                 pose={"pose": p, "covariance": cov})
    for ns, m in rec.get("/cmd_vel", []):
        yield "/cmd_vel", ns, build("geometry_msgs/msg/Twist", linear={"x": float(m["v"])},
                                    angular={"z": float(m["omega"])})
    for ns, m in rec.get("/plan", []):
        header = {"stamp": _time(m["time"]), "frame_id": MAP_FRAME}
        yield "/plan", ns, build("nav_msgs/msg/Path", header=header,
                                 poses=[{"header": header, "pose": _pose(*p[:3])} for p in m["poses"]])
    for topic in ("/objects", "/truth/objects"):
        for ns, m in rec.get(topic, []):
            yield topic, ns, build("visualization_msgs/msg/MarkerArray", markers=_markers(m, ns))
    # ---- /rosout: events and transcript, with their levels
    logs = [(ns, "mission", m) for ns, m in rec.get("/events", [])] + \
        [(ns, "mission.recovery", m) for ns, m in rec.get("/recoveries/log", [])] + \
        [(ns, f"mission.transcript.{m.get('name') or 'robot'}", m) for ns, m in rec.get("/transcript", [])]
    for ns, name, m in sorted(logs, key=lambda x: x[0]):
        yield "/rosout", ns, build("rcl_interfaces/msg/Log", stamp=_time(_stamp_s(m["timestamp"])),
                                   level=ROS_LEVEL.get(int(m.get("level", 2)), 20), name=name,
                                   msg=m["message"], file=m.get("file", ""), line=int(m.get("line", 0)))
    # ---- /behavior_tree_log: each tick's status changes, as Nav2 publishes them
    for ns, m, changes in bt_status_changes(rec):
        stamp = _time(m["time"])
        yield "/behavior_tree_log", ns, build(
            "nav2_msgs/msg/BehaviorTreeLog", timestamp=stamp,
            event_log=[{"timestamp": stamp, "node_name": name, "previous_status": prev, "current_status": cur}
                       for name, prev, cur in changes])
    for ns, m in rec.get("/truth/pose", []):
        yield "/truth/pose", ns, build("geometry_msgs/msg/PoseStamped",
                                       header={"stamp": _time(_stamp_s(m["timestamp"])), "frame_id": m["frame_id"]},
                                       pose=m["pose"])


def bt_status_changes(rec: dict) -> list[tuple[int, dict, list[tuple[str, str, str]]]]:
    """Per ``/tree`` tick with one: (log time ns, the tick, [(node name, previous status, status)])
    for each node ticked whose status differs from its status when last ticked (IDLE before its
    first tick), in the order they were ticked."""
    names = {n["id"]: n["name"] for n in rec["/tree/structure"][0][1]["nodes"]}
    last: dict[int, str] = {}
    out = []
    for ns, m in rec["/tree"]:
        changes = []
        for i, status, _message in m["ticked"]:
            cur = BT_STATUS.get(status, status)
            prev = last.get(i, "IDLE")
            if cur != prev:
                changes.append((names.get(i, str(i)), prev, cur))
            last[i] = cur
        if changes:
            out.append((ns, m, changes))
    return out


def _markers(m: dict, ns: int) -> list[dict]:
    """A ``foxglove.SceneUpdate`` as markers: DELETEALL first when it deletes all, then a sphere or a
    cylinder and a text for each entity."""
    out = []
    t = ns * 1e-9
    if any(d.get("type") == 1 for d in m.get("deletions", [])):
        out.append({"header": {"stamp": _time(t), "frame_id": MAP_FRAME}, "action": 3})
    for k, e in enumerate(m.get("entities", [])):
        kind = next((x["value"] for x in e.get("metadata", []) if x["key"] == "kind"), "object")
        header = {"stamp": _time(_stamp_s(e["timestamp"])), "frame_id": e["frame_id"]}
        tail = e["id"].rsplit("-", 1)[-1]
        mid = int(tail) if tail.isdigit() else k
        for prims, mtype in ((e.get("spheres", []), 2), (e.get("cylinders", []), 3), (e.get("cubes", []), 1)):
            for p in prims:
                out.append({"header": header, "ns": kind, "id": mid, "type": mtype, "action": 0, "pose": p["pose"],
                            "scale": p["size"], "color": p["color"]})
        for p in e.get("texts", []):
            out.append({"header": header, "ns": f"{kind}/label", "id": mid, "type": 9, "action": 0,
                        "pose": p["pose"], "scale": {"z": 0.12}, "color": p["color"], "text": p["text"]})
    return out


def _qos(latched: bool):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE, QosTime(0, 0), QosTime(0, 0),
               QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


def check_bag_dir(option: str, arg: str) -> Path:
    """The bag's directory: a name that does not exist yet or an empty directory, whose parent
    can be written to."""
    if not arg or "\0" in arg:
        raise ExportError(f"{option} {arg!r}: expected a directory name")
    out = Path(arg)
    if out.exists():
        if not out.is_dir():
            raise ExportError(f"{option} {arg}: exists and is not a directory")
        if any(out.iterdir()):
            raise ExportError(f"{option} {arg}: exists and is not empty (a bag is written to a new or empty directory)")
    parent = out.absolute().parent
    above = parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise ExportError(f"{option} {arg}: {above} is not a directory")
    if not os.access(above, os.W_OK | os.X_OK):
        raise ExportError(f"{option} {arg}: {above} is not writable")
    return out


def export_rosbag2(recording: str | Path, out: str | Path, *, option: str = "--rosbag2") -> dict[str, int]:
    """Write the bag of ``recording`` to the directory ``out`` (new, or empty); return its message
    counts by topic. Written into a temporary directory beside ``out`` and renamed into place:
    nothing is left half-written."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    recording = Path(recording)
    if not recording.is_file():
        raise ExportError(f"{recording}: no such file")
    out = check_bag_dir(option, str(out))
    rec = read_recording(recording)
    ts = typestore()
    build = Builder(ts)
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    except OSError as exc:
        raise ExportError(f"{option} {out}: cannot write there ({exc.strerror})") from None
    counts = {t: 0 for t in TOPICS}
    bag = scratch / out.name
    try:
        with Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {t: w.add_connection(t, typ, typestore=ts, offered_qos_profiles=[_qos(t in LATCHED)])
                     for t, typ in TOPICS.items()}
            w.set_custom_data("ros_distro", DISTRO)
            w.set_custom_data("typestore", "rosbags Stores.ROS2_JAZZY, nav2_msgs BehaviorTreeLog registered")
            w.set_custom_data("source", recording.name)
            for topic, ns, msg in bag_messages(rec, build):
                w.write(conns[topic], ns, ts.serialize_cdr(msg, TOPICS[topic]))
                counts[topic] += 1
        _name_distro(bag / "metadata.yaml")
        if out.exists():
            out.rmdir()  # (empty: checked)
        os.replace(bag, out)
    except OSError as exc:
        raise ExportError(f"{option} {out}: cannot write the bag ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return counts


def _name_distro(path: Path) -> None:
    """metadata.yaml's ``ros_distro`` names the distribution of the definitions (rosbags writes its
    own name there)."""
    text = path.read_text()
    path.write_text(text.replace("ros_distro: rosbags", f"ros_distro: {DISTRO}"))
