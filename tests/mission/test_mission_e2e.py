"""A whole mission in the simulator on a small world: real sensors, perception, localization,
planning, arm and speech; judged from ground truth. Also the `mission run` exit codes."""

from __future__ import annotations

import json
import subprocess
import sys


from simworlds import box_rows, box_world_doc, write_world
from sim.world_file import load_world


def small_world_doc(*, will_marry=True):
    doc = box_world_doc(
        name="e2e-room",
        grid={"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "rows": box_rows(5.0, 4.0)},
        robot={"start": {"x": 1.0, "y": 1.5, "yaw": 0.0}, "initial_guess": {"x": 1.15, "y": 1.4, "yaw": 0.15}},
        people=[
            {"name": "gargamel", "face": 3, "at": {"x": 1.5, "y": 3.7}, "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 40, "at": {"x": 3.5, "y": 3.7}, "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "green", "will_marry": will_marry},
        ],
        rings=[{"colour": "green", "at": {"x": 2.5, "y": 0.3}}],
        cylinders=[{"colour": "green", "at": {"x": 3.5, "y": 1.6}}],
        posters=[{"image": "ring:red", "at": {"x": 4.7, "y": 2.5}}],
    )
    doc["time_budget"] = 600
    return doc


def test_full_mission_succeeds_on_a_small_world(tmp_path):
    from mission.run import run_mission

    world = load_world(write_world(tmp_path, small_world_doc()))
    report = run_mission(world, seed=3, report_dir=tmp_path / "report")
    assert report["success"], report["reason"]
    st = report["story"]
    assert st["woman"] == "anna" and st["favourite_colour"] == "green"
    assert st["coin_in_well"] and st["ring_held_colour"] == "green" and st["judged_success"]
    assert report["collisions"] == 0
    assert report["sim_time_s"] < world.time_budget
    p = report["perception"]
    assert p["faces"]["matched"] == 2 and p["faces"]["false"] == 0 and p["faces"]["identity_accuracy"] == 1.0
    assert p["rings"]["false"] == 0  # the ring poster is not a ring
    assert p["faces"]["position_error_median_m"] < 0.05
    for f in ("report.json", "map.png", "tree.dot", "shown_to_gargamel.png"):
        assert (tmp_path / "report" / f).exists()
    saved = json.loads((tmp_path / "report" / "report.json").read_text())
    assert saved["success"] is True and saved["transcript"] and saved["events"]


def test_unwilling_woman_ends_in_failure_with_the_reason(tmp_path):
    path = write_world(tmp_path, small_world_doc(will_marry=False))
    r = subprocess.run([sys.executable, "-m", "mission.cli", "run", "--world", str(path), "--quiet", "--json"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 1, r.stderr
    report = json.loads(r.stdout)
    assert report["success"] is False and report["reason"] == "no willing woman (anna refused)"
    assert report["sim_time_s"] < 600


def test_bad_world_exits_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mission.cli", "run", "--world", str(tmp_path / "none.yaml")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
