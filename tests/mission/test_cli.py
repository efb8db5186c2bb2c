"""The mission CLI: --version, --help everywhere, drive's JSON, one-line errors with exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mission.cli import build_parser, main, parse_commands, InputError
from simworlds import box_world_doc, write_world


def run(*args):
    return subprocess.run([sys.executable, "-m", "mission.cli", *args], capture_output=True, text=True, timeout=300)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("mission ")


def _commands(parser, prefix=()):
    yield prefix
    for action in parser._actions:
        if action.__class__.__name__ == "_SubParsersAction":
            for name, sub in action.choices.items():
                yield from _commands(sub, prefix + (name,))


@pytest.mark.parametrize("cmd", list(_commands(build_parser())))
def test_help_on_every_command(cmd, capsys):
    with pytest.raises(SystemExit) as e:
        main([*cmd, "--help"])
    assert e.value.code == 0
    assert "usage: mission" in capsys.readouterr().out


def test_drive_json_reports_poses_contacts_and_frames(tmp_path):
    world = write_world(tmp_path, box_world_doc())
    frames = tmp_path / "frames"
    r = run("drive", "--world", str(world), "--commands", "0.4,0,1.5;0,1.0,1", "--frames", str(frames), "--json")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    out = json.loads(r.stdout)  # stdout is pure JSON (pybullet's banner silenced)
    for key in ("true_pose", "odometry_pose", "contacts", "frames", "sensor_sha256"):
        assert key in out
    assert out["contacts"] == 0
    assert out["true_pose"]["x"] == pytest.approx(1.0 + 0.4 * 1.5 - 0.4 ** 2 / 2, abs=0.08)  # accel limit 1 m/s^2
    assert out["frames"] == len(list(frames.glob("rgb_*.png"))) > 5
    assert out["depth_frames"] == len(list(frames.glob("depth_*.png")))
    again = json.loads(run("drive", "--world", str(world), "--commands", "0.4,0,1.5;0,1.0,1", "--json").stdout)
    assert again["sensor_sha256"] != out["sensor_sha256"]  # without --frames the camera is off
    # the same motion: the camera's frames only split the physics' long steps (sim/simulator.py)
    assert all(again["true_pose"][k] == pytest.approx(out["true_pose"][k], abs=1e-3) for k in ("x", "y", "yaw"))


@pytest.mark.parametrize("bad", ["", "1,2", "a,b,c", "0.1,0,-1", "0.1,0,2;x"])
def test_bad_commands_one_line_exit_2(tmp_path, bad):
    world = write_world(tmp_path, box_world_doc())
    r = run("drive", "--world", str(world), "--commands", bad)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mission: error: --commands") or "argument --commands" in lines[0]
    assert "Traceback" not in r.stderr


def test_parse_commands():
    assert parse_commands("0.2,0,1; 0,0.5,2") == [(0.2, 0.0, 1.0), (0.0, 0.5, 2.0)]
    with pytest.raises(InputError, match="segment 2"):
        parse_commands("0.2,0,1;0,1")


def test_unknown_world_and_bad_arguments_exit_2(tmp_path):
    r = run("drive", "--world", str(tmp_path / "nope.yaml"), "--commands", "0,0,1")
    assert r.returncode == 2 and "world file not found" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run("world", "generate", "--seed", "x", "-o", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    r = run("world", "render", "default", "-o", str(tmp_path / "missing_dir" / "top.png"))
    assert r.returncode == 2 and "does not exist" in r.stderr


def _tree_without(tmp_path, *args, hide_dot=False):
    """`mission tree` in a fresh interpreter that asserts pybullet is never imported; with
    ``hide_dot`` graphviz's `dot` is off the PATH."""
    import os

    code = ("import sys\n"
            "from mission.cli import main\n"
            f"rc = main({list(args)!r})\n"
            "assert 'pybullet' not in sys.modules, 'mission tree pulled in pybullet'\n"
            "sys.exit(rc)\n")
    env = dict(os.environ)
    if hide_dot:
        env["PATH"] = str(tmp_path)  # nothing there: no dot
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)


def test_tree_dot_and_ascii_need_neither_graphviz_nor_pybullet(tmp_path):
    r = _tree_without(tmp_path, "tree", "--format", "dot", hide_dot=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("digraph") and "Priorities -> Propose;" in r.stdout and "Priorities -> Wander;" in r.stdout
    r = _tree_without(tmp_path, "tree", "--format", "ascii", hide_dot=True)
    assert r.returncode == 0 and "Priorities" in r.stdout and "Sense" in r.stdout
    r = _tree_without(tmp_path, "tree", "--format", "svg", "-o", str(tmp_path / "t.svg"), hide_dot=True)
    assert r.returncode == 2 and "graphviz" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "t.svg").exists()


def test_tree_svg_with_graphviz_and_py_trees_render_from_the_factory(tmp_path):
    import shutil

    if shutil.which("dot") is None:
        pytest.skip("graphviz's dot is not installed")
    r = _tree_without(tmp_path, "tree", "--format", "svg", "-o", str(tmp_path / "t.svg"))
    assert r.returncode == 0, r.stderr
    assert "<svg" in (tmp_path / "t.svg").read_text()
    render = shutil.which("py-trees-render") or str(__import__("pathlib").Path(sys.executable).parent / "py-trees-render")
    r = subprocess.run([render, "mission.tree.create_root"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    dot = (tmp_path / "matchmaker.dot").read_text()
    assert "Priorities" in dot and "Propose" in dot


def test_python_dash_m_mission_is_the_mission_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mission", "tree", "--format", "ascii"], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 0 and "Priorities" in r.stdout
    r = subprocess.run([sys.executable, "-m", "mission", "run", "--seed", "x"], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--seed" in r.stderr


def test_world_validate_json_gives_the_counts(capsys):
    import json

    from mission.cli import main

    assert main(["world", "validate", "default", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["valid"] is True and d["name"] == "default" and d["rings"] == 5 and d["cylinders"] == 4
