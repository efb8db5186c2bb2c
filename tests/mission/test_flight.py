"""The flight recorder: what it writes (every channel, Foxglove's schemas, one /tree record per
tick), the tree captured before composites invalidate their children, and the commands that read a
recording back (replay, diff, why). Missions on the small e2e world with a short budget."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import jsonschema
import py_trees
import pytest
from mcap.reader import make_reader

from mission.testing import FakeRobot, fresh_blackboard
from mission.cli import main
from mission.flight.reading import Recording
from mission.flight.recorder import CHANNELS, FlightRecorder
from mission.flight.rerun import rebuild
from mission.flight.schemas import FOXGLOVE, SCHEMAS
from simworlds import write_world
from sim.world_file import load_world
from test_mission_e2e import small_world_doc

S = py_trees.common.Status


def messages(path):
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name
                   for c in reader.get_summary().channels.values()}
        for _s, channel, m in reader.iter_messages():
            if channel.message_encoding == "json":  # (/scan is CDR: see the scans' test)
                out.setdefault(channel.topic, []).append((m.log_time, json.loads(m.data)))
    return out, schemas


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """The small world with a 70 s budget (Gargamel has answered by then): seed 3 twice, seed 4
    once, each recorded."""
    from mission.run import run_mission

    tmp = tmp_path_factory.mktemp("flight")
    doc = small_world_doc()
    doc["time_budget"] = 70
    world = load_world(write_world(tmp, doc))
    out = {}
    for name, seed in (("a", 3), ("a2", 3), ("b", 4)):
        out[name] = tmp / f"{name}.mcap"
        out[name + "_report"] = run_mission(world, seed=seed, record=out[name])
    return out


def test_every_channel_is_written_with_its_schema_and_one_tree_record_per_tick(short_runs):
    msgs, schemas = messages(short_runs["a"])
    assert schemas == CHANNELS
    empty = {t for t in CHANNELS if not msgs.get(t) and t != "/scan"}
    assert empty <= {"/recoveries", "/recoveries/log"}, f"channels with no messages: {empty}"  # no recovery needed in 70 s here
    report = short_runs["a_report"]
    ticks = msgs["/tree"]
    assert [m["tick"] for _, m in ticks] == list(range(len(ticks)))
    assert len(ticks) == round(report["sim_time_s"] / 0.1) + 1  # a tick every 0.1 s, the first at 0
    for topic, name in CHANNELS.items():  # every JSON message valid against its channel's schema
        for _, m in msgs.get(topic, [])[:50] if name in SCHEMAS else ():
            jsonschema.validate(m, SCHEMAS[name])
    assert set(FOXGLOVE) <= set(CHANNELS.values())  # Foxglove's panels need no set-up
    # stamped in simulated time
    t_last, last = ticks[-1]
    assert abs(t_last * 1e-9 - last["time"]) < 1e-6 and abs(last["time"] - report["sim_time_s"]) < 0.11
    scan = msgs["/scan/exact"][-1][1]
    assert len(scan["ranges"]) == 360 and math.isclose(scan["end_angle"] - scan["start_angle"], 2 * math.pi, rel_tol=0.02)
    writers = {w["writer"] for _, m in msgs["/blackboard"] for w in m["writes"]}
    assert {"Pose from scans", "Journal", "Objects from RGB-D"} <= writers
    assert report["recording"]["messages"]["/tree"] == len(ticks)
    # the camera's mount on /tf once, as the robot tells it (/meta's camera_info)
    cam = msgs["/meta"][0][1]["camera_info"]
    mounts = [m for _, m in msgs["/tf"] if m["parent_frame_id"] == "base_footprint"]
    (camera,) = [m for m in mounts if m["child_frame_id"] != "laser"]
    info = rebuild(cam)
    assert camera["child_frame_id"] == info.frame_id
    assert [camera["translation"][k] for k in "xyz"] == list(info.mount_xyz)
    assert math.isclose(2 * math.atan2(camera["rotation"]["y"], camera["rotation"]["w"]), info.mount_pitch, abs_tol=1e-12)


def test_the_tree_is_captured_before_composites_invalidate_their_children(tmp_path):
    """Tick 0: the ring job is under way (its approach RUNNING, with a message); tick 1: a
    higher-priority job takes over and py_trees invalidates every node of the ring job. The
    recording still has each node as it was last ticked, with its message."""
    fresh_blackboard()

    class Going(py_trees.behaviour.Behaviour):
        def update(self):
            self.feedback_message = "follow: 1.20 m to go"
            return S.RUNNING

    class FromTick(py_trees.behaviour.Behaviour):
        def __init__(self, name, k):
            super().__init__(name)
            self.k, self.n = k, 0

        def update(self):
            self.n += 1
            return S.SUCCESS if self.n > self.k else S.FAILURE

    going = Going("Go to the ring")
    ring = py_trees.composites.Sequence("Ring", memory=True, children=[py_trees.behaviours.Success("Stow"), going])
    root = py_trees.composites.Selector("Priorities", memory=False, children=[FromTick("Propose", 1), ring])
    tree = py_trees.trees.BehaviourTree(root)
    robot = FakeRobot()
    rec = FlightRecorder(tmp_path / "f.mcap", robot)
    rec.start(tree, robot.static_map())
    for _ in range(2):
        tree.tick()
        rec.tick(robot.now())
        robot.step(0.1)
    rec.close()
    assert going.status == S.INVALID and ring.status == S.INVALID  # what py_trees leaves after tick 1
    r = Recording(tmp_path / "f.mcap")
    names = {n["id"]: n["name"] for n in r.nodes}
    st = {names[i]: v for i, v in r.statuses_at(1).items()}
    assert st["Go to the ring"] == ("RUNNING", "follow: 1.20 m to go", 0)
    assert st["Stow"][::2] == ("SUCCESS", 0) and st["Propose"] == ("SUCCESS", "", 1)


def test_scans_and_odometry_are_written_with_their_frames_and_finite_ranges(tmp_path):
    """JSON has no infinities: a scan's +inf (no return) is written beyond range_max, its -inf
    (closer than range_min, REP 117) as 0, below range_min, and the web view draws neither; the
    exact ranges come back for a rerun. Odometry carries its frames (odom, base_footprint), the
    scan sits in base_footprint at the laser's mount."""
    import base64
    import zlib

    import numpy as np

    from mission.flight.rerun import ReplayRobot, rebuild
    from mission.web.data import ViewBuilder
    from robot_api.messages import LaserScan

    robot = FakeRobot()
    rec = FlightRecorder(tmp_path / "f.mcap", robot)
    tree = py_trees.trees.BehaviourTree(py_trees.behaviours.Success("Done"))
    rec.start(tree, robot.static_map())
    robot.step(0.1)
    assert rec.robot.read_odometry()
    ranges = np.array([1.0, np.inf, -np.inf, np.nan], dtype=np.float32)
    rec.scan(LaserScan(0.1, -math.pi, math.pi / 2, ranges, 0.12, 8.0, mount_xy=(0.05, 0.0)))
    tree.tick()
    rec.tick(robot.now())
    rec.close()
    msgs, _ = messages(tmp_path / "f.mcap")
    scan = msgs["/scan/exact"][0][1]
    assert scan["ranges"] == [1.0, 9.0, 0.0, 9.0]
    assert scan["frame_id"] == "base_footprint" and scan["pose"]["position"]["x"] == 0.05
    back = rebuild(scan["exact"])
    assert back.frame_id == "laser" and np.array_equal(back.ranges[:3], ranges[:3]) and np.isnan(back.ranges[3])
    odom = msgs["/odom"][0][1]
    assert (odom["frame_id"], odom["child_frame_id"]) == ("odom", "base_footprint")
    replay = ReplayRobot(Recording(tmp_path / "f.mcap", inputs=True))
    replay.at(0)
    o = replay.read_odometry()[0]
    assert (o.frame_id, o.child_frame_id) == ("odom", "base_footprint")
    view = ViewBuilder()
    view.add("/scan/exact", scan)
    z = np.frombuffer(zlib.decompress(base64.b64decode(view.chunk()["scan"]["z"])), "<u2")
    assert np.cumsum(z, dtype=np.uint16).tolist() == [100, 0, 0, 0]  # centimetres, 0: nothing drawn


def test_diff_same_world_and_seed_is_identical_another_seed_is_not(short_runs, capsys):
    assert main(["diff", str(short_runs["a"]), str(short_runs["a2"])]) == 0
    assert "identical on the robot-side channels" in capsys.readouterr().out
    assert main(["diff", str(short_runs["a"]), str(short_runs["b"])]) == 1
    out = capsys.readouterr().out
    assert out.startswith("first difference at tick ")
    assert main(["diff", str(short_runs["a"]), str(short_runs["b"]), "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert not d["identical"] and out.startswith(f"first difference at tick {d['first_difference']['tick']} ")
    assert main(["diff", str(short_runs["a"]), str(short_runs["a2"]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True


def test_replay_at_a_time_shows_each_node_as_last_ticked(short_runs, capsys):
    assert main(["replay", str(short_runs["a"]), "--at", "20", "--format", "json"]) == 0
    snap = json.loads(capsys.readouterr().out)
    assert abs(snap["time"] - 20.0) < 0.11
    by_name = {n["name"]: n for n in snap["nodes"]}
    assert by_name["Matchmaker"]["status"] == "RUNNING" and by_name["Pose from scans"]["status"] == "SUCCESS"
    assert "/robot/pose" in snap["blackboard"]
    assert main(["replay", str(short_runs["a"]), "--tick", "5"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("tick 5 of ") and "[*] Matchmaker: RUNNING" in text and "blackboard:" in text


def test_why_of_a_world_without_a_willing_woman_names_the_reason_and_her_case(tmp_path):
    path = write_world(tmp_path, small_world_doc(will_marry=False))
    r = subprocess.run([sys.executable, "-m", "mission", "run", "--world", str(path), "--quiet", "--record",
                        str(tmp_path / "f.mcap")], capture_output=True, text=True, timeout=900)
    assert r.returncode == 1, r.stderr
    r = subprocess.run([sys.executable, "-m", "mission", "why", str(tmp_path / "f.mcap"), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    why = json.loads(r.stdout)
    assert why["outcome"] == "failure" and why["reason"] == "no willing woman (anna refused)"
    assert why["women"] == {"anna": "she refused"}
    steps = [s for _, s in why["steps"]]
    assert steps[-1] == "mission failed: no willing woman (anna refused)" and "anna is out: she refused" in steps[-3:]


@pytest.mark.parametrize("argv, expected", [
    (["replay", "nothere.mcap"], "nothere.mcap: no such file"),
    (["why", "{bad}"], "not a flight recording"),
    (["diff", "{bad}", "{bad}"], "not a flight recording"),
])
def test_bad_recordings_are_one_line_exit_2(tmp_path, capsys, argv, expected):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not mcap")
    argv = [a.replace("{bad}", str(bad)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err


def rerun_without_simulator(recording, cwd) -> str:
    """``mission replay RECORDING --rerun`` in a fresh interpreter; its output, after checking that
    it exited 0, made the same decisions at every tick, and never imported pybullet or sim."""
    code = ("import sys\nfrom mission.cli import main\n"
            f"rc = main(['replay', {str(recording)!r}, '--rerun'])\n"
            "print('pybullet imported' if 'pybullet' in sys.modules or 'sim' in sys.modules else 'no simulator')\n"
            "sys.exit(rc)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=cwd)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "the same decisions at every one of" in r.stdout and "no simulator" in r.stdout
    return r.stdout


def test_rerun_reproduces_the_mission_without_the_simulator(short_runs, tmp_path):
    """The tree and the robot-side services rerun from the recorded inputs make the same decisions
    at every tick, and pybullet (the simulator) is never imported."""
    out = rerun_without_simulator(short_runs["a"], tmp_path)
    assert f"{len(Recording(short_runs['a']).ticks)} ticks" in out


def test_rerun_names_the_first_decision_that_differs(short_runs, capsys, monkeypatch):
    """A changed tree (the time budget's message) diverges at once, and the rerun says where."""
    from mission.tree import TimeBudget

    update = TimeBudget.update

    def changed(self):
        status = update(self)
        self.feedback_message = "changed: " + self.feedback_message
        return status

    monkeypatch.setattr(TimeBudget, "update", changed)
    assert main(["replay", str(short_runs["a"]), "--rerun"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("rerun: first difference at tick 0 ") and "'Time budget'" in out and "changed: " in out


def test_scan_is_a_ros2_laser_scan_whose_no_return_beams_foxglove_does_not_draw(tmp_path):
    """/scan is a sensor_msgs/msg/LaserScan in CDR (its ros2msg schema embedded): decoded as that
    schema defines it (Foxglove's own mcap-ros2-support), +inf and -inf are kept, and only the
    ranges within [range_min, range_max] are points (what Foxglove draws of a ROS scan); the
    laser's mount is a frame on /tf."""
    import numpy as np

    from mcap_ros2.decoder import DecoderFactory
    from robot_api.messages import LaserScan

    robot = FakeRobot()
    rec = FlightRecorder(tmp_path / "f.mcap", robot)
    tree = py_trees.trees.BehaviourTree(py_trees.behaviours.Success("Done"))
    rec.start(tree, robot.static_map())
    ranges = np.array([1.0, np.inf, -np.inf, np.nan, 7.5], dtype=np.float32)
    rec.scan(LaserScan(0.1, -math.pi, math.pi / 2, ranges, 0.12, 8.0, mount_xy=(0.05, 0.0)))
    tree.tick()
    rec.tick(robot.now())
    rec.close()
    with open(tmp_path / "f.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        (ch,) = [c for c in summary.channels.values() if c.topic == "/scan"]
        assert (ch.message_encoding, summary.schemas[ch.schema_id].encoding) == ("cdr", "ros2msg")
        (_s, _c, _m, scan), = list(reader.iter_decoded_messages(topics=["/scan"]))
    r = np.asarray(scan.ranges, dtype=np.float32)
    assert r.tobytes() == ranges.tobytes() and scan.header.frame_id == "laser"
    drawn = (r >= scan.range_min) & (r <= scan.range_max)  # NaN compares False: not drawn either
    assert drawn.tolist() == [True, False, False, False, True]
    assert scan.header.stamp.sec == 0 and scan.header.stamp.nanosec == 100_000_000
    assert math.isclose(scan.angle_max, -math.pi + 4 * math.pi / 2, rel_tol=1e-6)
    msgs, _ = messages(tmp_path / "f.mcap")
    mounts = [m for _, m in msgs["/tf"] if m["child_frame_id"] == "laser"]
    assert len(mounts) == 1 and mounts[0]["parent_frame_id"] == "base_footprint"
    assert mounts[0]["translation"]["x"] == 0.05


def test_the_scene_update_schema_has_every_primitive_of_foxglove_scene_entity():
    entity = FOXGLOVE["foxglove.SceneUpdate"]["properties"]["entities"]["items"]["properties"]
    assert {"arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"} <= set(entity)
    assert set(entity["lines"]["items"]["properties"]) == {"type", "pose", "thickness", "scale_invariant", "points",
                                                           "color", "colors", "indices"}
    assert "foxglove.LaserScan" not in CHANNELS.values()  # /scan is a ROS 2 LaserScan (inf is not drawn)
