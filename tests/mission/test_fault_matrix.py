"""The fault matrix's figures (no missions needed) and the --faults / --matrix / --cells arguments."""

from __future__ import annotations

import pytest

from mission.cli import main
from mission.fault_matrix import matrix_cells, parse_cells, summarize_cell, trim, wilson
from sim.faults import FAULT_NAMES


def test_wilson_interval_known_values():
    lo, hi = wilson(8, 10)  # the textbook example: 0.490 to 0.943
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.7225, abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)
    lo, hi = wilson(50, 100)
    assert lo == pytest.approx(1 - hi) and lo < 0.5 < hi
    assert wilson(5, 10)[1] - wilson(5, 10)[0] > wilson(50, 100)[1] - wilson(50, 100)[0]  # narrower with n
    with pytest.raises(ValueError):
        wilson(11, 10)


def run(seed, ok, t, *, reason="eva said yes", hang=False, crash=False, rec=None, inj=None):
    return {"seed": seed, "success": ok, "reason": reason, "sim_time_s": t, "stopped_by_run_loop": hang,
            **({"crash": True} if crash else {}), "recoveries": {"counts": rec or {}},
            "faults": {"spec": "x", "counts": inj or {}}}


def test_cell_summary():
    nominal = {1: run(1, True, 500.0), 2: run(2, True, 600.0), 3: run(3, False, 900.0, reason="time budget exceeded"),
               4: run(4, True, 550.0)}
    runs = [run(1, True, 520.0, rec={"replan": 2, "spin": 1}, inj={"scan_drop": 10}),
            run(2, True, 660.0, rec={"replan": 1}, inj={"scan_drop": 12}),
            run(3, True, 700.0),  # nominal failed on this seed: no extra time
            run(4, False, 930.0, reason="time budget exceeded", hang=True),
            run(5, False, None, reason="crash: ValueError: x", crash=True)]
    s = summarize_cell("scan_drop", "scan_drop=0.5", runs, nominal)
    assert (s["missions"], s["successes"], s["success_rate"]) == (5, 3, 0.6)
    lo, hi = wilson(3, 5)
    assert s["wilson_95"] == [round(lo, 4), round(hi, 4)]
    assert s["failure_reasons"] == {"time budget exceeded": 1, "crash: ValueError: x": 1}
    assert s["hangs"] == 1 and s["crashes"] == 1
    assert s["median_extra_sim_time_s"] == 40.0 and s["extra_time_seeds"] == 2  # median of +20, +60
    assert s["recoveries"] == {"replan": 3, "spin": 1}
    assert s["injections"] == {"scan_drop": 22}
    assert s["median_sim_time_s"] == 680.0
    empty = summarize_cell("kidnap", "kidnap=0.5", [], nominal)
    assert empty["missions"] == 0 and empty["success_rate"] is None and empty["median_extra_sim_time_s"] is None


def test_trim_keeps_the_figures_and_drops_the_bulk():
    report = {**run(3, True, 500.0, rec={"spin": 2}), "transcript": [[0, "robot", "hi"]] * 100,
              "faults": {"spec": "mild", "injections": [[0.1, "scan_drop", "3 beams"]] * 100, "counts": {"scan_drop": 100}},
              "recoveries": {"counts": {"spin": 2}, "list": [[1.0, "spin", "stuck"]] * 2}}
    t = trim(report)
    assert "transcript" not in t and t["faults"] == {"spec": "mild", "counts": {"scan_drop": 100}}
    assert t["recoveries"] == {"counts": {"spin": 2}} and t["seed"] == 3 and t["success"] is True


def test_matrix_cells():
    cells = matrix_cells()
    assert list(cells)[0] == "nominal" and cells["nominal"] == "none"
    assert all(cells[n] == f"{n}=0.5" for n in FAULT_NAMES)
    assert list(cells)[-3:] == ["mild", "moderate", "severe"]
    assert list(parse_cells("kidnap,severe")) == ["nominal", "kidnap", "severe"]


@pytest.mark.parametrize("argv, words", [
    (["run", "--faults", "camera_drop=2"], ["--faults camera_drop=2", "[0, 1]"]),
    (["run", "--faults", "typo=0.5"], ["--faults typo=0.5", "unknown fault 'typo'"]),
    (["eval", "--seeds", "1-2", "--faults", "scan_drop=0.5@x"], ["--faults scan_drop=0.5@x", "start 'x'"]),
    (["eval", "--seeds", "1", "--matrix", "--faults", "mild"], ["--faults mild", "--matrix"]),
    (["eval", "--seeds", "1", "--cells", "kidnap"], ["--cells kidnap", "only with --matrix"]),
    (["eval", "--seeds", "1", "--matrix", "--cells", "kidnap,nope"], ["--cells kidnap,nope", "'nope'"]),
    (["drive", "--commands", "0.1,0,1", "--faults", "silence=1,silence=1"], ["--faults", "twice"]),
])
def test_bad_faults_arguments_one_line_exit_2_nothing_written(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    extra = {"run": ["--report", str(out)], "eval": ["-o", str(tmp_path / "eval.json")],
             "drive": ["--frames", str(out)]}[argv[0]]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mission: error: ") and "\n" not in err
    for w in words:
        assert w in err, (w, err)
    assert list(tmp_path.iterdir()) == []


def test_report_carries_the_faults(tmp_path):
    """A 6 s mission (no perception): the report's faults entry; none by default."""
    from mission.run import run_mission
    from simworlds import box_world

    world = box_world(tmp_path, time_budget=6.0)
    r = run_mission(world, seed=1, noise="none", perception=None, faults="kidnap=0.5@2+1,scan_drop=0.2")
    f = r["faults"]
    assert f["spec"] == "kidnap=0.5@2+1,scan_drop=0.2" and f["counts"]["kidnap"] == 1 and f["counts"]["scan_drop"] > 30
    assert [e[1] for e in f["injections"]].count("kidnap") == 1
    assert all(len(e) == 3 and isinstance(e[0], float) for e in f["injections"])
    assert "recoveries" in r
    nominal = run_mission(world, seed=1, noise="none", perception=None)
    assert nominal["faults"] == {"spec": "none", "injections": [], "counts": {}}


def fake_runner(cell, spec, seed, noise, world_path):
    """Stands in for a mission: fails the kidnap cell on odd seeds, 10 s slower than nominal."""
    ok = not (cell == "kidnap" and seed % 2)
    return {"cell": cell, "seed": seed, "success": ok, "reason": "eva said yes" if ok else "lost",
            "sim_time_s": 500.0 + seed + (10.0 if cell != "nominal" else 0.0), "stopped_by_run_loop": False,
            "recoveries": {"counts": {"relocalize": 1} if cell == "kidnap" else {}},
            "faults": {"spec": spec, "counts": {}}, "world": world_path}


def test_run_matrix_with_a_fake_mission(tmp_path, capsys):
    import argparse
    import json

    from mission.fault_matrix import run_matrix
    from rich.console import Console

    args = argparse.Namespace(cells="kidnap", keep_worlds=str(tmp_path / "worlds"), jobs=1, noise="none",
                              output=str(tmp_path / "m.json"))
    assert run_matrix(args, [1, 2], Console(stderr=True), runner=fake_runner) == 0
    doc = json.loads((tmp_path / "m.json").read_text())
    cells = {c["cell"]: c for c in doc["cells"]}
    assert list(cells) == ["nominal", "kidnap"] and doc["seeds"] == [1, 2]
    k = cells["kidnap"]
    assert (k["missions"], k["successes"], k["failure_reasons"]) == (2, 1, {"lost": 1})
    assert k["median_extra_sim_time_s"] == 10.0 and k["recoveries"] == {"relocalize": 2}
    assert cells["nominal"]["success_rate"] == 1.0
    assert [r["seed"] for r in doc["runs"]["kidnap"]] == [1, 2]
    assert doc["runs"]["kidnap"][0]["world"].endswith("world.yaml")  # one world per seed, shared by the cells
    assert doc["runs"]["kidnap"][0]["world"] == doc["runs"]["nominal"][0]["world"]
    assert "fault matrix" in capsys.readouterr().out
