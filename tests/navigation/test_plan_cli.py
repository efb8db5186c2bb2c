"""``mission plan`` exit codes and output; ``mission bench planners`` argument checks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mission.cli import main
from navigation.grid import OCCUPIED, OccupancyGrid


@pytest.fixture
def map_yaml(tmp_path):
    """Two 1.5 m x 1.5 m rooms at 0.05 m, origin (-1, -1), split by a wall at x = 0.5."""
    data = np.zeros((30, 61), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = data[:, 30] = OCCUPIED
    grid = OccupancyGrid(data=data, resolution=0.05, origin=(-1.0, -1.0, 0.0))
    grid.to_pgm(tmp_path / "rooms.pgm")
    path = tmp_path / "rooms.yaml"
    path.write_text(grid.map_server_yaml("rooms.pgm"))
    return str(path)


@pytest.mark.parametrize("planner", ["grid", "lattice"])
def test_plan_json_exit_0(map_yaml, capsys, planner):
    headings = ["--headings", "8"] if planner == "lattice" else []  # the grid planner has none
    rc = main(["plan", "--map", map_yaml, "--start", "-0.6,-0.6,0", "--goal", "-0.1,-0.2,1.57",
               "--planner", planner, *headings, "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["ok"] and out["planner"] == planner
    assert out["poses"][0][:2] == pytest.approx([-0.6, -0.6], abs=1e-3)
    assert math.hypot(out["poses"][-1][0] + 0.1, out["poses"][-1][1] + 0.2) <= 0.08
    assert out["cost"] > 0 and out["expansions"] > 0 and out["planning_time_s"] > 0


def test_plan_text_output(map_yaml, capsys):
    assert main(["plan", "--map", map_yaml, "--start", "-0.6,-0.6,0", "--goal", "-0.2,-0.6,0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("lattice:") and len(lines[1].split()) == 3


@pytest.mark.parametrize("goal, reason", [("1.0,-0.2,0", "no_path_found"), ("0.525,-0.2,0", "goal_occupied")])
def test_no_path_exit_1_with_reason(map_yaml, capsys, goal, reason):
    rc = main(["plan", "--map", map_yaml, "--start", "-0.6,-0.6,0", "--goal", goal, "--json"])
    cap = capsys.readouterr()
    assert rc == 1
    assert json.loads(cap.out)["reason"] == reason
    assert cap.err.startswith("mission: no path: ") and len(cap.err.splitlines()) == 1


def test_start_occupied_exit_1(map_yaml, capsys):
    assert main(["plan", "--map", map_yaml, "--start", "-0.99,-0.99,0", "--goal", "-0.2,-0.6,0"]) == 1
    assert "StartOccupied" in capsys.readouterr().err


@pytest.mark.parametrize("args, fragment", [
    (["--start", "0,x,0", "--goal", "0,0,0"], "--start"),
    (["--start", "0,0", "--goal", "0,0,0"], "--start"),
    (["--start", "0,0,0", "--goal", "nan,0,0"], "--goal"),
    (["--start", "0,0,0", "--goal", "0,0,0", "--headings", "12"], "--headings"),
    (["--start", "0,0,0", "--goal", "0,0,0", "--planner", "rrt"], "--planner"),
])
def test_bad_input_exit_2(map_yaml, capsys, args, fragment):
    with pytest.raises(SystemExit) as exc:  # argparse errors exit from the parser
        rc = main(["plan", "--map", map_yaml, *args])
        raise SystemExit(rc)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and fragment in err and len(err.strip().splitlines()) == 1


def test_missing_map_exit_2(tmp_path, capsys):
    assert main(["plan", "--map", str(tmp_path / "none.yaml"), "--start", "0,0,0", "--goal", "1,1,0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mission: error: ") and "not found" in err


def test_bench_needs_at_least_5_runs(capsys):
    assert main(["bench", "planners", "--runs", "2"]) == 2
    assert "--runs" in capsys.readouterr().err


def test_plan_reports_compilation_apart(map_yaml, capsys):
    import numba

    from mission.commands.plan import compile_timer

    with compile_timer() as t:
        numba.njit(lambda x: x + 1)(1)  # a fresh function: compiled here
    assert t.seconds > 0
    with compile_timer() as t:
        pass
    assert t.seconds == 0
    assert main(["plan", "--map", map_yaml, "--start", "-0.6,-0.6,0", "--goal", "-0.1,-0.2,1.57", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["compile_time_s"] >= 0 and 0 < out["planning_time_s"] < 5


def test_numba_cache_goes_to_the_users_cache_directory(tmp_path):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = ("import numba, navigation, os; from numba.core import config; "
            "print(os.environ['NUMBA_CACHE_DIR']); print(config.CACHE_DIR)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    want = str(tmp_path / "gargamel-mission" / "numba")
    assert out.stdout.split() == [want, want]
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")  # the user's own choice wins
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(tmp_path / "mine")] * 2
