"""Parameter files (``mission params``, ``--params FILE``): the dump loads back to the defaults,
the tree and services built with it equal those built without, overrides reach the nodes, and
every bad file is one line, exit 2, nothing written."""

from __future__ import annotations

import dataclasses

import numpy as np
import py_trees
import pytest
import yaml

from behaviours.params import RobotParams
from behaviours.services import RobotServices
from mission.testing import FakeRobot, FakeTracker, fresh_blackboard
from mission.cli import main
from mission.commands.common import InputError
from mission.params import NOT_PARAMETERS, MissionParams, digest, dump, from_dict, load_file
from mission.tree import create_root


def dumped(tmp_path, comments=True):
    path = tmp_path / "p.yaml"
    path.write_text(dump(comments=comments))
    return path


# ------------------------------------------------------------------------------------ the file


@pytest.mark.parametrize("comments", [True, False])
def test_the_dump_loads_back_to_the_defaults_field_by_field(tmp_path, comments):
    p = load_file(dumped(tmp_path, comments))
    assert p == MissionParams()
    assert _leaves(p) == _leaves(MissionParams())  # field by field (floats exact)


def test_mission_params_prints_every_parameter_with_comments(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    doc = yaml.safe_load(out)
    assert set(doc) == {"run", "services", "behaviours", "perception"}
    assert "sim" not in doc
    leaves = _leaves(MissionParams())
    assert len(leaves) > 250
    for path in leaves:  # every parameter is in the file, but the ones that are not parameters
        node = doc
        for k in path.split("."):
            node = node[k]
    assert "tick: 0.1  # s of simulated time between ticks" in out
    assert "v_max: 0.5" in out and "max_particles: 5000" in out and "confirm_count: 4" in out
    for path in NOT_PARAMETERS:
        assert path not in leaves


def test_a_part_of_the_file_keeps_the_rest_at_the_defaults(tmp_path):
    f = tmp_path / "part.yaml"
    f.write_text("behaviours:\n  approach:\n    no_progress: 9\nservices:\n  localization:\n    max_particles: 3000\n")
    p = load_file(f)
    assert p.behaviours.approach.no_progress == 9.0 and isinstance(p.behaviours.approach.no_progress, float)
    assert p.services.localization.max_particles == 3000
    assert dataclasses.replace(p, behaviours=MissionParams().behaviours, services=MissionParams().services) == MissionParams()
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing\n")
    assert load_file(empty) == MissionParams()


def test_digest_depends_on_values_not_layout():
    assert digest({"run": {"tick": 0.1, "grace": 30.0}}) == digest({"run": {"grace": 30.0, "tick": 0.1}})
    assert digest({"run": {"tick": 0.1}}) != digest({"run": {"tick": 0.2}})


# ------------------------------------------------------------------------------------ the tree


def _build(robot_params):
    """The mission tree set up on a fake robot; services with ``robot_params`` (None: the old way)."""
    fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0))
    services = RobotServices(robot, rng=np.random.default_rng(0), detectors=[], tracker=FakeTracker(),
                             robot_params=robot_params)
    root = create_root(time_budget=300.0)
    py_trees.trees.BehaviourTree(root).setup(timeout=15, robot=robot, services=services)
    return root, services


def _node_params(root) -> list:
    out = []
    for n in root.iterate():
        entry = [n.name, type(n).__name__]
        for attr in ("params", "pursuit", "final_pose", "progress", "second_pass"):
            if hasattr(n, attr) and dataclasses.is_dataclass(getattr(n, attr)):
                entry.append((attr, getattr(n, attr)))
        out.append(tuple(entry))
    return out


def test_tree_and_services_with_the_dumped_file_equal_those_without(tmp_path):
    old_root, old_services = _build(None)
    new_root, new_services = _build(load_file(dumped(tmp_path)).robot)
    default_root, _ = _build(RobotParams())
    old, new = _node_params(old_root), _node_params(new_root)
    assert old == new == _node_params(default_root)
    assert sum(len(e) > 2 for e in new) >= 20  # the approaches, the arm, localize, exploration
    assert new_services.params == old_services.params
    assert new_services.pf.params == old_services.pf.params
    assert new_services.lost.params == old_services.lost.params
    assert new_services.obstacles.params == old_services.obstacles.params
    assert new_services.sync.params == old_services.sync.params
    assert new_services.planner("grid").params == old_services.planner("grid").params
    assert new_services.planner("lattice").params == old_services.planner("lattice").params
    loc = next(n for n in new_root.iterate() if type(n).__name__ == "Localize")
    assert loc.params.attempts == 4 and loc.params.retry_delay == 3.0  # the mission's, as before


def test_perception_with_the_dumped_file_equals_the_defaults(tmp_path):
    from mission.run import build_perception

    robot = FakeRobot()
    old_dets, old_tracker = build_perception(robot)
    new_dets, new_tracker = build_perception(robot, load_file(dumped(tmp_path)).perception)
    assert [d.params for d in old_dets] == [d.params for d in new_dets]
    assert old_tracker.params == new_tracker.params


def test_overrides_reach_the_nodes_the_services_and_the_detectors(tmp_path):
    f = tmp_path / "o.yaml"
    f.write_text("""
behaviours:
  approach: {no_progress: 9.5}
  follower:
    pure_pursuit: {v_max: 0.3}
    final_pose: {v_max: 0.1}
    progress: {min_distance: 0.2}
  arm: {ring_past: 0.05}
  localize: {attempts: 2}
  second_pass: {max_range: 1.5}
services:
  localization: {max_particles: 3000}
  grid: {time_budget_s: 1.0}
  sync: {tolerance: 0.04}
perception:
  robustifier: {face: {confirm_count: 6}}
  rings: {pick_distance: 0.40}
""")
    p = load_file(f)
    root, services = _build(p.robot)
    kinds = {}
    for n in root.iterate():
        kinds.setdefault(type(n).__name__, []).append(n)
    assert all(a.params.no_progress == 9.5 and a.pursuit.v_max == 0.3 and a.final_pose.v_max == 0.1
               and a.progress.min_distance == 0.2 for a in kinds["Approach"])
    assert all(n.params.ring_past == 0.05 for k in ("PickRing", "TossCoin", "HangRing", "DropRing", "StowArm",
                                                     "HookWatch") for n in kinds.get(k, []))
    assert kinds["Localize"][0].params.attempts == 2 and kinds["Localize"][0].params.retry_delay == 3.0
    assert kinds["NextPoint"][0].second_pass.max_range == 1.5
    assert services.pf.params.max_particles == 3000 and services.sync.params.tolerance == 0.04
    assert services.planner("grid").params.time_budget_s == 1.0
    from story import goals
    from mission.run import build_perception

    dets, tracker = build_perception(FakeRobot(), p.perception)
    assert tracker.params.face.confirm_count == 6 and tracker.params.face.merge_distance == 0.6
    assert dets[1].params.pick_distance == 0.40
    lo, hi = goals.pick_reach(services)
    lo0, hi0 = goals.pick_reach(_build(None)[1])
    assert lo == lo0 and hi == pytest.approx(hi0 - 0.005)  # ring_past / 2 more


def test_parameters_given_to_a_constructor_are_kept_at_setup():
    from behaviours.motion import Approach, ApproachParams

    mine = ApproachParams(no_progress=1.0)
    a = Approach("a", lambda bb, s: None, params=mine)
    b = Approach("b", lambda bb, s: None)
    p = from_dict({"behaviours": {"approach": {"no_progress": 7}}}).robot
    services = type("S", (), {"robot_params": p})()
    for node in (a, b):
        node.setup(robot=FakeRobot(), services=services)
    assert a.params is mine and b.params.no_progress == 7.0


# ------------------------------------------------------------------------------------ a real run


def test_mission_params_then_run_with_it_gives_the_same_report(tmp_path, capsys):
    """``mission params > p.yaml; mission run --params p.yaml``: a 40 s mission on the box world
    (localize, explore, detectors, approaches) gives the same report, wall-clock figures aside."""
    import json

    from simworlds import box_world_doc, write_world

    world = write_world(tmp_path / "w", box_world_doc(time_budget=40.0))
    assert main(["params"]) == 0
    (tmp_path / "p.yaml").write_text(capsys.readouterr().out)
    reports = []
    for extra in ([], ["--params", str(tmp_path / "p.yaml")]):
        main(["run", "--world", str(world), "--seed", "2", "--json", *extra])
        reports.append(json.loads(capsys.readouterr().out))
    for r in reports:
        r.pop("wall_time_s")
        r.pop("real_time_factor")
    assert reports[0] == reports[1]
    assert reports[0]["sim_time_s"] >= 40.0 and reports[0]["detections"] > 0
    assert any("confirmed" in e for _, e in reports[0]["events"])


def test_mission_eval_hands_the_file_to_each_job(tmp_path, monkeypatch):
    import json

    import mission.run
    from mission.commands import eval as ev
    from simworlds import write_world

    doc = {"behaviours": {"approach": {"no_progress": 8}}}
    jobs = ev.eval_jobs([1, 2], None, "none", "none", str(tmp_path), None, doc)
    assert [j["params"] for j, _ in jobs] == [digest(doc)] * 2 and all(json.loads(a[-1]) == doc for _, a in jobs)
    assert len({a for _, a in jobs}) == 2  # hashable (the engines key results by their arguments)
    assert "params" not in ev.eval_jobs([1], None, "none", "none", str(tmp_path), None)[0][0]
    seen = []
    monkeypatch.setattr(mission.run, "run_mission", lambda world, **kw: seen.append(kw["params"]) or
                        {"world": world.name, "seed": 1, "success": True, "reason": "ok"})
    world = write_world(tmp_path / "w")
    ev._one(1, "none", str(tmp_path), world_file=str(world), params=jobs[0][1][-1])
    ev._one(1, "none", str(tmp_path), world_file=str(world))
    assert seen[0].behaviours.approach.no_progress == 8.0 and seen[1] is None


def test_a_real_eval_runs_each_mission_with_the_file(tmp_path, capsys):
    """Two 3 s missions through ``mission eval`` (worker processes): the file's tick shows in the
    simulated time, and in the jobs' keys."""
    from mission.results import read_results
    from simworlds import box_world_doc, write_world

    world = write_world(tmp_path / "tiny", box_world_doc(time_budget=3.0))
    (tmp_path / "tick.yaml").write_text("run:\n  tick: 0.25\n")
    common = ["eval", "--worlds", str(world), "--seeds", "1", "--jobs", "1", "--no-recordings", "--json"]
    main(common + ["--jsonl", str(tmp_path / "a.jsonl")])
    main(common + ["--jsonl", str(tmp_path / "b.jsonl"), "--params", str(tmp_path / "tick.yaml")])
    capsys.readouterr()
    (a,), (b,) = (read_results(tmp_path / n)[0] for n in ("a.jsonl", "b.jsonl"))
    assert "params" not in a["job"] and b["job"]["params"] == digest({"run": {"tick": 0.25}})
    assert a["report"]["sim_time_s"] == pytest.approx(3.1) and b["report"]["sim_time_s"] == pytest.approx(3.25)
    # resuming the file made with other parameters: its missions are not these
    assert main(common + ["--jsonl", str(tmp_path / "a.jsonl"), "--resume", "--params", str(tmp_path / "tick.yaml")]) == 2
    err = capsys.readouterr().err
    assert "are not jobs of this eval" in err and f"params {digest({'run': {'tick': 0.25}})}" in err


def test_a_recording_made_with_a_file_carries_it_and_reruns_the_same(tmp_path, capsys):
    """``replay --rerun`` of a mission run with ``--params`` builds its services and tree with the
    recorded parameters (a slower localization spin here): the same decisions at every tick."""
    from mission.flight.reading import Recording
    from simworlds import box_world_doc, write_world

    world = write_world(tmp_path / "w", box_world_doc(time_budget=15.0))
    (tmp_path / "p.yaml").write_text("behaviours:\n  localize:\n    omega: 0.6\n")
    for name, extra in (("default", []), ("slow", ["--params", str(tmp_path / "p.yaml")])):
        main(["run", "--world", str(world), "--seed", "1", "--quiet", "--record", str(tmp_path / f"{name}.mcap"),
              *extra])
    assert "params" not in Recording(tmp_path / "default.mcap", inputs=True).meta
    meta = Recording(tmp_path / "slow.mcap", inputs=True).meta
    assert meta["params"]["behaviours"]["localize"]["omega"] == 0.6
    assert from_dict(meta["params"]) == load_file(tmp_path / "p.yaml")
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "slow.mcap"), "--rerun"]) == 0
    assert "the same decisions at every one of" in capsys.readouterr().out
    from mission.flight.rerun import rerun

    rec = Recording(tmp_path / "slow.mcap", inputs=True)
    rec.meta.pop("params")  # without them the rerun spins at the default rate: it differs at once
    assert "velocity commands" in rerun(rec)["divergence"]["what"]


def _matrix_runner(cell, spec, seed, noise, world_path, recordings=None, params=None):
    """Stands in for a matrix mission; says which parameters it got."""
    return {"cell": cell, "seed": seed, "success": True, "reason": f"params {params}", "sim_time_s": 1.0,
            "stopped_by_run_loop": False, "recoveries": {"counts": {}}, "faults": {"spec": spec, "counts": {}},
            "world": world_path}


def test_eval_matrix_hands_the_file_to_each_job(tmp_path):
    import argparse
    import json

    from rich.console import Console

    from mission.fault_matrix import run_matrix

    doc = {"run": {"grace": 10}}
    args = argparse.Namespace(cells="kidnap", keep_worlds=str(tmp_path / "worlds"), jobs=1, noise="none",
                              output=str(tmp_path / "m.json"), params_doc=doc)
    assert run_matrix(args, [1], Console(stderr=True), runner=_matrix_runner, jsonl=tmp_path / "m.jsonl") == 0
    runs = json.loads((tmp_path / "m.json").read_text())["runs"]
    assert [json.loads(r["reason"][len("params "):]) for c in runs.values() for r in c] == [doc] * 2
    lines = [json.loads(line) for line in (tmp_path / "m.jsonl").read_text().splitlines()]
    assert [rec["job"]["params"] for rec in lines if "job" in rec] == [digest(doc)] * 2


# ------------------------------------------------------------------------------------ bad files


BAD = [
    ("run:\n  tick: fast\n", ["run.tick", "expected a number", "'fast'"]),
    ("run:\n  tick: '0.1'\n", ["run.tick", "expected a number"]),
    ("services:\n  grid:\n    smooth: 1\n", ["services.grid.smooth", "expected true or false"]),
    ("services:\n  localization:\n    max_particles: true\n", ["max_particles", "expected an integer"]),
    ("services:\n  localization:\n    max_particles: 5000.0\n", ["max_particles", "expected an integer"]),
    ("services:\n  localization:\n    alpha1: true\n", ["services.localization.alpha1", "expected a number"]),
    ("run:\n  tick: .nan\n", ["run.tick", "finite"]),
    ("run:\n  tick: 0\n", ["run.tick", "(0, 1]"]),
    ("run:\n  grace: -1\n", ["run.grace", ">= 0"]),
    ("services:\n  inflation:\n    inflation_radius: 0.1\n", ["services.inflation.inflation_radius", "robot_radius"]),
    ("services:\n  lattice:\n    headings: 12\n", ["services.lattice.headings", "8 or 16"]),
    ("perception:\n  faces:\n    min_size: [20]\n", ["perception.faces.min_size", "a list of 2"]),
    ("perception:\n  faces:\n    scales: []\n", ["perception.faces.scales", "non-empty"]),
    ("perception:\n  faces:\n    min_size: [20, x]\n", ["perception.faces.min_size[1]", "integer"]),
    ("perception:\n  faces: 3\n", ["perception.faces", "expected a mapping"]),
    ("nosuch:\n  a: 1\n", ["nosuch", "unknown namespace", "run, services, behaviours, perception"]),
    ("sim:\n  noise: harsh\n", ["sim", "not robot parameters"]),
    ("behaviours:\n  arm:\n    ring_pastt: 0.1\n", ["behaviours.arm.ring_pastt", "unknown key", "ring_past"]),
    ("behaviours:\n  follower:\n    pure_pursuit:\n      goal_xy_tolerance: 0.2\n",
     ["goal_xy_tolerance", "behaviours.approach.coarse_xy_tolerance"]),
    ("services:\n  robot_radius: 0.2\n", ["services.robot_radius", "not used"]),
    ("run:\n  1: 2\n", ["run", "parameter names"]),
    ("perception:\n  faces:\n    cascade: nosuch.xml\n", ["perception.faces.cascade", "Haar cascade file"]),
    ("perception:\n  faces:\n    cascade: /etc/hostname\n", ["perception.faces.cascade", "<opencv_storage>"]),
    ("run: [1\n", ["not valid YAML", "line 2"]),
    ("run:\n  tick: 0.1\n  tick: 0.2\n", ["'tick' given twice", "line 3"]),
    ("- run\n", ["expected a mapping of namespaces"]),
    ("run: !!python/object:os.system {}\n", ["not valid YAML"]),
    ("run:\n\ttick: 1\n", ["not valid YAML"]),
]


@pytest.mark.parametrize("text, words", BAD)
@pytest.mark.parametrize("command", [["run"], ["eval", "--seeds", "1"], ["perceive"], ["bench", "mission"],
                                     ["params", "--check"]])
def test_bad_parameter_files_are_one_line_exit_2_nothing_written(text, words, command, tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    out = tmp_path / "out"
    extra = {"run": ["--report", str(out)], "eval": ["-o", str(tmp_path / "eval.json")]}.get(command[0], [])
    option = [str(f)] if command[0] == "params" else ["--params", str(f)]
    assert main(command + option + extra) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mission: error: ") and "Traceback" not in err, err
    assert str(f) in lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


@pytest.mark.parametrize("name, words", [("nope.yaml", "parameter file not found"), (".", "got a directory"),
                                         ("/dev/null", "a device or a pipe"), ("a\x00b", "NUL")])
def test_missing_or_unusable_parameter_files(name, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--params", name, "--report", "out"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--params" in err and words in err, err
    assert list(tmp_path.iterdir()) == []


def test_undecodable_parameter_file(tmp_path, capsys):
    f = tmp_path / "bin.yaml"
    f.write_bytes(b"run:\n  tick: \xff\xfe\n")
    with pytest.raises(InputError, match="cannot read the parameter file"):
        load_file(f)


# ------------------------------------------------------------------------------------ helpers


def _leaves(obj, path="") -> dict:
    out = {}
    for f in dataclasses.fields(obj):
        key = f"{path}.{f.name}" if path else f.name
        if key in NOT_PARAMETERS:
            continue
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out.update(_leaves(v, key))
        else:
            out[key] = v
    return out
