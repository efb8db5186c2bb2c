"""``mission export FILE.mcap --rosbag2 DIR``: the bag of a short recorded mission read back by
rosbags' reader (types from the bag's own definitions) and by Foxglove's mcap-ros2-support: every
topic's count from the recording's, the scans bit for bit (inf included), one parent per frame and
every scan transformable to map, every status change of /tree on /behavior_tree_log; bad input is
one line, exit 2, nothing written."""

from __future__ import annotations

import collections
import json
import math
import os
from pathlib import Path

import numpy as np
import py_trees
import pytest

pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from mission.testing import FakeRobot  # noqa: E402
from mission.cli import main  # noqa: E402
from mission.flight.recorder import FlightRecorder  # noqa: E402
from mission.flight.rerun import rebuild  # noqa: E402
from mission.flight.rosbag2 import DISTRO, TOPICS, export_rosbag2, read_recording  # noqa: E402
from robot_api.messages import LaserScan  # noqa: E402
from simworlds import write_world  # noqa: E402
from sim.world_file import load_world  # noqa: E402
from test_mission_e2e import small_world_doc  # noqa: E402


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The small world with a 70 s budget, recorded, exported, and both read back."""
    from mission.run import run_mission

    tmp = tmp_path_factory.mktemp("rosbag")
    doc = small_world_doc()
    doc["time_budget"] = 70
    world = load_world(write_world(tmp, doc))
    record = tmp / "flight.mcap"
    run_mission(world, seed=3, record=record)
    assert main(["export", str(record), "--rosbag2", str(tmp / "bag")]) == 0
    return {"record": record, "rec": read_recording(record), "bag": tmp / "bag", "msgs": read_bag(tmp / "bag")}


def read_bag(path: Path) -> dict[str, list]:
    """topic -> [(log time ns, message)], the types built from the bag's own definitions."""
    out: dict[str, list] = collections.defaultdict(list)
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as r:
        for conn, ns, raw in r.messages():
            out[conn.topic].append((ns, r.deserialize(raw, conn.msgtype)))
    return out


def expected_counts(rec: dict) -> dict[str, int]:
    """What the recording has of each thing the bag carries."""
    n = {t: len(rec.get(t, [])) for t in ("/pose", "/cmd_vel", "/plan", "/objects", "/truth/pose",
                                           "/truth/objects")}
    samples = sum(len(m["samples"]) for _, m in rec["/odom"])
    return {**n, "/scan": len(rec["/scan/exact"]), "/clock": len(rec["/tree"]), "/odom": samples, "/tf": samples, "/tf_static": 1, "/map": 1,
            "/rosout": sum(len(rec.get(t, [])) for t in ("/events", "/recoveries/log", "/transcript")),
            "/behavior_tree_log": sum(1 for c in status_changes(rec).values() if c)}


def status_changes(rec: dict) -> dict[int, list]:
    """tick -> [(node name, previous, status)] from /tree: each node ticked whose status differs
    from when it was last ticked (IDLE before; py_trees' INVALID is Nav2's IDLE)."""
    names = {n["id"]: n["name"] for n in rec["/tree/structure"][0][1]["nodes"]}
    last, out = {}, {}
    for _, m in rec["/tree"]:
        out[m["tick"]] = []
        for i, status, _msg in m["ticked"]:
            status = "IDLE" if status == "INVALID" else status
            if status != last.get(i, "IDLE"):
                out[m["tick"]].append((names[i], last.get(i, "IDLE"), status))
            last[i] = status
    return out


def test_every_topic_has_the_recordings_messages(short):
    msgs, rec = short["msgs"], short["rec"]
    counts = {t: len(msgs.get(t, [])) for t in TOPICS}
    assert counts == expected_counts(rec)
    assert all(counts.values()), counts  # every topic has messages
    meta = (short["bag"] / "metadata.yaml").read_text()
    assert f"ros_distro: {DISTRO}" in meta and "storage_identifier: mcap" in meta
    for ns, m in msgs["/clock"]:
        assert m.clock.sec * 10**9 + m.clock.nanosec == ns


def test_scan_ranges_are_bit_identical_with_inf(short):
    msgs, rec = short["msgs"], short["rec"]
    for (ns, m), (rns, r) in zip(msgs["/scan"], rec["/scan/exact"], strict=True):
        s = rebuild(r["exact"])
        assert ns == rns and m.header.frame_id == s.frame_id == "laser"
        assert s.ranges.dtype == np.float32 and m.ranges.dtype == np.float32
        assert m.ranges.tobytes() == s.ranges.tobytes()
        assert (m.range_min, m.range_max) == (np.float32(s.range_min), np.float32(s.range_max))
        assert math.isclose(m.angle_max, s.angles[-1], abs_tol=1e-6)


def test_infinities_survive_the_export(tmp_path):
    """REP 117: +inf no return, -inf closer than range_min, NaN invalid: kept as they were read."""
    robot = FakeRobot()
    rec = FlightRecorder(tmp_path / "f.mcap", robot)
    tree = py_trees.trees.BehaviourTree(py_trees.behaviours.Success("Done"))
    rec.start(tree, robot.static_map())
    robot.step(0.1)
    rec.robot.read_odometry()
    ranges = np.array([1.0, np.inf, -np.inf, np.nan], dtype=np.float32)
    rec.scan(LaserScan(0.1, -math.pi, math.pi / 2, ranges, 0.12, 8.0, mount_xy=(0.05, 0.0)))
    tree.tick()
    rec.tick(robot.now())
    rec.close()
    export_rosbag2(tmp_path / "f.mcap", tmp_path / "bag")
    (_, scan), = read_bag(tmp_path / "bag")["/scan"]
    assert scan.ranges.tobytes() == ranges.tobytes()
    assert np.isposinf(scan.ranges[1]) and np.isneginf(scan.ranges[2]) and np.isnan(scan.ranges[3])


def test_messages_decode_with_mcap_ros2_support(short):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (bagfile,) = short["bag"].glob("*.mcap")
    counts = collections.Counter()
    scans = iter(short["msgs"]["/scan"])
    with open(bagfile, "rb") as f:
        for _s, ch, _m, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[ch.topic] += 1
            if ch.topic == "/scan":
                assert np.asarray(d.ranges, dtype=np.float32).tobytes() == next(scans)[1].ranges.tobytes()
            elif ch.topic == "/behavior_tree_log":
                assert all(e.current_status in ("IDLE", "RUNNING", "SUCCESS", "FAILURE") for e in d.event_log)
    assert dict(counts) == {t: len(v) for t, v in short["msgs"].items()}


def _lookup(table: dict, child: str, t_ns: int):
    """The transform (parent, x, y, yaw) of ``child`` at ``t_ns``: the one stamped then, or
    between two (the nearer), as tf2 has it within its buffer; None if outside."""
    stamps = table.get(child)
    if not stamps:
        return None
    ts = [s for s, _ in stamps]
    if not ts[0] <= t_ns <= ts[-1]:
        return None
    i = int(np.searchsorted(ts, t_ns))
    return stamps[i][1]


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2))


def test_tf_tree_has_one_parent_per_frame_and_every_scan_reaches_map(short):
    msgs, rec = short["msgs"], short["rec"]
    parents: dict[str, set] = collections.defaultdict(set)
    table: dict[str, list] = collections.defaultdict(list)
    static = {}
    for _ns, m in msgs["/tf_static"]:
        for tf in m.transforms:
            parents[tf.child_frame_id].add(tf.header.frame_id)
            static[tf.child_frame_id] = tf.header.frame_id
    for _ns, m in msgs["/tf"]:
        for tf in m.transforms:
            parents[tf.child_frame_id].add(tf.header.frame_id)
            t = tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec
            tr = tf.transform
            table[tf.child_frame_id].append((t, (tf.header.frame_id, tr.translation.x, tr.translation.y,
                                                 _yaw(tr.rotation))))
    assert {c: p for c, p in parents.items() if len(p) != 1} == {}  # REP 105: one parent per frame
    assert {c: next(iter(p)) for c, p in parents.items()} == {"odom": "map", "base_footprint": "odom",
                                                              "laser": "base_footprint", "camera": "base_footprint"}
    for ns, scan in msgs["/scan"]:  # every scan at its stamp: laser -> base_footprint -> odom -> map
        assert static[scan.header.frame_id] == "base_footprint"
        t = scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec
        assert _lookup(table, "base_footprint", t) is not None and _lookup(table, "odom", t) is not None, t
    for _ns, m in msgs["/objects"]:
        assert all(mk.header.frame_id == "map" for mk in m.markers)
    # map -> odom -> base_footprint at each recorded estimate is the estimate (/tf of the recording)
    for _ns, m in [x for x in rec["/tf"] if x[1]["parent_frame_id"] == "map"][::25]:
        t = m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"]
        _, ox, oy, oth = _lookup(table, "odom", t)
        _, bx, by, bth = _lookup(table, "base_footprint", t)
        x, y = ox + math.cos(oth) * bx - math.sin(oth) * by, oy + math.sin(oth) * bx + math.cos(oth) * by
        q = m["rotation"]
        est_yaw = math.atan2(2 * q["w"] * q["z"], 1 - 2 * q["z"] ** 2)
        assert math.hypot(x - m["translation"]["x"], y - m["translation"]["y"]) < 1e-6
        assert abs(math.remainder(oth + bth - est_yaw, 2 * math.pi)) < 1e-6


def test_behavior_tree_log_holds_every_status_change_of_tree(short):
    msgs, rec = short["msgs"], short["rec"]
    logged = [(m.timestamp.sec * 10**9 + m.timestamp.nanosec,
               [(e.node_name, e.previous_status, e.current_status) for e in m.event_log])
              for _ns, m in msgs["/behavior_tree_log"]]
    times = {m["tick"]: round(m["time"] * 1e9) for _, m in rec["/tree"]}
    expected = [(times[tick], ch) for tick, ch in status_changes(rec).items() if ch]
    assert logged == expected
    assert sum(len(c) for _, c in logged) > 0


def test_latched_topics_and_map(short):
    from rosbags.rosbag2 import Reader

    with Reader(short["bag"]) as r:
        durability = {c.topic: {q.durability.name for q in c.ext.offered_qos_profiles} for c in r.connections}
    assert durability["/tf_static"] == durability["/map"] == {"TRANSIENT_LOCAL"}
    assert durability["/scan"] == {"VOLATILE"}
    (_, grid), = short["msgs"]["/map"]
    meta_grid = rebuild(short["rec"]["/meta"][0][1]["grid"])
    data = np.asarray(grid.data).reshape(grid.info.height, grid.info.width)
    assert set(np.unique(data)) <= {-1, 0, 100}
    ours = np.flipud(np.asarray(meta_grid.data))
    assert np.array_equal(data == 100, ours > 0) and np.array_equal(data == -1, ours < 0)
    assert math.isclose(grid.info.resolution, meta_grid.resolution, rel_tol=1e-6)


@pytest.mark.parametrize("case", ["missing", "not_a_recording", "not_empty", "a_file"])
def test_bad_input_is_one_line_exit_2_nothing_written(short, tmp_path, capsys, case):
    src, dest = str(short["record"]), tmp_path / "out"
    if case == "missing":
        src = str(tmp_path / "nope.mcap")
    elif case == "not_a_recording":
        src = str(tmp_path / "x.mcap")
        Path(src).write_text("not mcap")
    elif case == "not_empty":
        dest.mkdir()
        (dest / "keep").write_text("x")
    elif case == "a_file":
        dest.write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["export", src, "--rosbag2", str(dest)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mission: error: ")
    assert (os.path.basename(src) in err[0]) if case in ("missing", "not_a_recording") else ("--rosbag2" in err[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing half-written, no temporary left


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_directory_is_exit_2(short, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert main(["export", str(short["record"]), "--rosbag2", str(ro / "bag")]) == 2
        assert "--rosbag2" in capsys.readouterr().err and not any(ro.iterdir())
    finally:
        ro.chmod(0o755)


def test_run_writes_the_bag_of_its_recording(tmp_path, capsys):
    doc = small_world_doc()
    doc["time_budget"] = 20
    world = write_world(tmp_path, doc)
    assert main(["run", "--world", str(world), "--quiet", "--json", "--rosbag2", str(tmp_path / "bag")]) in (0, 1)
    report = json.loads(capsys.readouterr().out)
    counts = {t: len(v) for t, v in read_bag(tmp_path / "bag").items()}
    assert counts == {t: c for t, c in report["rosbag2"]["messages"].items() if c}
    assert counts["/clock"] == round(report["sim_time_s"] / 0.1) + 1
    assert main(["run", "--world", str(world), "--no-record", "--rosbag2", str(tmp_path / "b2")]) == 2


def test_eval_rosbag2_writes_each_kept_recordings_bag_beside_it(short, tmp_path, capsys):
    import shutil

    from mission.commands.eval import bags_of

    kept = tmp_path / "seed-3.mcap"
    shutil.copy(short["record"], kept)
    reports = [{"success": False, "recording": {"file": str(kept)}}, {"success": True}]
    bags_of(reports)
    assert reports[0]["recording"]["rosbag2"] == str(tmp_path / "seed-3.rosbag2")
    assert (tmp_path / "seed-3.rosbag2" / "metadata.yaml").is_file()
    bags_of(reports)  # a bag already there: a warning, the eval's results stand
    assert "mission: warning: --rosbag2" in capsys.readouterr().err
    assert main(["eval", "--seeds", "1", "--no-recordings", "--rosbag2"]) == 2


def test_log_levels_in_the_recording_and_on_rosout(short):
    """The short mission fails (time budget): its last event is an ERROR (foxglove.Log 4, rcl 40);
    plain events are INFO."""
    events = short["rec"]["/events"]
    failed = [m for _, m in events if m["message"].startswith("mission failed")]
    assert failed and all(m["level"] == 4 for m in failed)
    assert any(m["level"] == 2 for _, m in events)
    rosout = [m for _, m in short["msgs"]["/rosout"]]
    assert [m.level for m in rosout if m.msg.startswith("mission failed")] == [40] * len(failed)
    assert {m.name for m in rosout} >= {"mission", "mission.transcript.robot", "mission.transcript.heard"}


def test_a_warning_event_keeps_its_level_through_copies():
    import copy
    import logging
    import pickle

    from behaviours.events import Event

    e = Event(1.5, "obstacle on the path, replanning", logging.WARNING)
    assert e == (1.5, "obstacle on the path, replanning") and tuple(e) == (1.5, "obstacle on the path, replanning")
    for c in (copy.deepcopy(e), copy.copy(e), pickle.loads(pickle.dumps(e))):
        assert c == e and c.level == logging.WARNING


def test_humble_has_the_same_definitions_of_every_type_the_bag_uses():
    """What README says of Humble: after `ros2 bag reindex`, its nodes decode what the bag plays."""
    from rosbags.typesys.base import Nodetype

    from mission.flight.rosbag2 import typestore

    humble, jazzy = get_typestore(Stores.ROS2_HUMBLE), typestore()
    used: set[str] = set()

    def walk(name):
        if name in used:
            return
        used.add(name)
        for _f, (t, d) in jazzy.fielddefs[name][1]:
            if t == Nodetype.NAME:
                walk(d)
            elif t in (Nodetype.ARRAY, Nodetype.SEQUENCE) and d[0][0] == Nodetype.NAME:
                walk(d[0][1])

    for t in TOPICS.values():
        walk(t)
    ros = sorted(n for n in used if not n.startswith("nav2_msgs/"))
    assert len(ros) > 20
    assert [n for n in ros if n not in humble.fielddefs or humble.fielddefs[n][1] != jazzy.fielddefs[n][1]] == []
    # (constants aside: Jazzy's Marker adds ARROW_STRIP, which the bag does not use)
    assert [n for n in ros if humble.hash_rihs01(n) != jazzy.hash_rihs01(n)] == []
