"""Rough edges of the command line (issue 12): ``plan --map default``, ``--headings`` with the grid
planner, where ``bench planners`` finds the shared maps, command groups alone, the dot graph's name.
Bad input: one line naming the argument, exit 2, no traceback."""

from __future__ import annotations

import argparse
import json

import pytest

from mission.cli import build_parser, main


def one_error(argv, capsys) -> str:
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "Traceback" not in err, (rc, out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mission: error: "), lines
    return lines[0]


# ------------------------------------------------------------------------------------------ plan


def test_plan_map_default_is_the_bundled_worlds_map(capsys):
    from navigation.grid import OccupancyGrid
    from sim.assets import default_map_path, default_world_path
    from sim.world_file import load_world

    world = load_world(default_world_path())
    assert (OccupancyGrid.from_map_server(default_map_path()).data == world.grid.data).all()
    x, y, _ = world.start
    gx, gy, _ = world.initial_guess
    assert main(["plan", "--map", "default", "--start", f"{x},{y},0", "--goal", f"{gx},{gy},0",
                 "--planner", "grid", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] and out["planner"] == "grid"


@pytest.mark.parametrize("headings", ["8", "16"])
def test_plan_headings_with_the_grid_planner_is_refused_first(headings, tmp_path, capsys):
    line = one_error(["plan", "--map", str(tmp_path / "none.yaml"), "--start", "0,0,0", "--goal", "1,1,0",
                      "--planner", "grid", "--headings", headings], capsys)
    assert line.startswith(f"mission: error: --headings {headings}: ") and "--planner lattice" in line


class Planned(Exception):
    pass


@pytest.mark.parametrize("argv, headings", [([], 16), (["--headings", "8"], 8), (["--planner", "grid"], 16)])
def test_plan_headings_reach_the_planner(argv, headings, monkeypatch):
    import mission.commands.plan as plan

    def make(kind, costmap, h):
        raise Planned(kind, h)

    monkeypatch.setattr(plan, "warm_up", lambda kind, h: None)
    monkeypatch.setattr(plan, "_make_planner", make)
    with pytest.raises(Planned) as got:
        main(["plan", "--map", "default", "--start", "0,0,0", "--goal", "1,1,0", *argv])
    assert got.value.args[1] == headings


# ------------------------------------------------------------------------------------------ bench maps


def test_bench_maps_are_looked_for_under_the_current_directory(tmp_path, monkeypatch):
    from mission.bench import planners

    monkeypatch.chdir(tmp_path)
    (tmp_path / "shared" / "maps").mkdir(parents=True)
    path, why = planners.find_maps_dir(None)
    assert path == tmp_path / "shared" / "maps" and why == ""
    work = tmp_path / "checkout"
    work.mkdir()
    monkeypatch.chdir(work)  # ../shared/maps
    assert planners.find_maps_dir(None)[0] == work / ".." / "shared" / "maps"


def test_bench_maps_after_pip_install_are_not_looked_for_beside_the_package(tmp_path, monkeypatch):
    from mission.bench import planners

    site = tmp_path / "site-packages"
    (site / "mission" / "bench").mkdir(parents=True)
    (tmp_path / "shared" / "maps").mkdir(parents=True)  # beside site-packages: not the user's maps
    monkeypatch.setattr(planners, "__file__", str(site / "mission" / "bench" / "planners.py"))
    monkeypatch.chdir(site)
    assert planners.default_maps_dirs() == [site / "shared" / "maps", site / ".." / "shared" / "maps"]
    # a source checkout (pyproject.toml at its top) also looks beside it
    (site / "pyproject.toml").write_text("")
    assert planners.default_maps_dirs()[-1] == tmp_path / "shared" / "maps"


def test_bench_planners_without_maps_skips_them_saying_where_it_looked(tmp_path, monkeypatch, capsys):
    from mission.bench import planners

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(planners, "default_maps_dirs", lambda: [tmp_path / "shared" / "maps"])
    monkeypatch.setattr(planners, "bench_task", lambda name, *a, **k: {"task": name, "error": "not run here"})
    assert main(["bench", "planners", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["task"] for r in doc["results"]] == ["s_maze"]
    assert len(doc["skipped"]) == 2
    for line in doc["skipped"]:
        assert "no shared maps directory (looked in " in line and "--maps DIR" in line
        assert str(tmp_path / "shared" / "maps") in line


def test_bench_planners_maps_option_must_be_a_directory(tmp_path, capsys):
    line = one_error(["bench", "planners", "--maps", str(tmp_path / "nope")], capsys)
    assert line == f"mission: error: --maps {tmp_path / 'nope'}: expected a directory of maps"


# ------------------------------------------------------------------------------------------ groups, tree


def _groups(parser, prefix=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield prefix
            for name, sub in action.choices.items():
                yield from _groups(sub, prefix + (name,))


def test_every_command_group_alone_prints_its_usage_and_exits_2(capsys):
    groups = list(_groups(build_parser()))
    assert {(), ("world",), ("bench",)} <= set(groups)
    for group in groups:
        assert main(list(group)) == 2, group
        out, err = capsys.readouterr()
        assert err == "" and out.startswith(f"usage: mission {' '.join(group)}".rstrip()), (group, out)


def test_dot_graph_has_the_missions_name(tmp_path, capsys):
    from mission.tree import DOT_GRAPH_NAME

    assert main(["tree", "--format", "dot"]) == 0
    assert capsys.readouterr().out.startswith(f"digraph {DOT_GRAPH_NAME} {{\n")
    assert main(["tree", "--format", "dot", "--blackboard", "-o", str(tmp_path / "t.dot")]) == 0
    assert (tmp_path / "t.dot").read_text().startswith("digraph gargamel_mission {")
    assert "pastafarianism" not in (tmp_path / "t.dot").read_text()


# ---------------------------------------------------------------------------------- output paths

@pytest.mark.parametrize("argv", [
    ["world", "generate", "--seed", "1", "-o", "/proc/nope/w"],
    ["world", "generate", "--seed", "1", "--hard", "-o", "/proc/nope/w"],
    ["run", "--world", "default", "--report", "/proc/nope/r"],
    ["tree", "-o", "/proc/nope.dot"],
])
def test_an_output_path_that_cannot_be_written_is_one_line_before_anything_starts(argv, capsys):
    """Issue 23: these gave a traceback (exit 1), ``run`` after the mission had started: the
    directory that exists above the path takes no files (/proc), which only a probe finds."""
    line = one_error(argv, capsys)
    assert "/proc" in line and "cannot write" in line


def test_world_generate_on_the_bundled_worlds_map_by_default(tmp_path, capsys):
    """``--map default`` means the bundled world's map, as for ``mission plan`` (it was "map file
    not found"): the story placed anew on that arena, its map written beside it."""
    from navigation.grid import OccupancyGrid
    from sim.assets import default_map_path
    from sim.world_file import load_world

    assert main(["world", "generate", "--seed", "3", "--map", "default", "-o", str(tmp_path / "w")]) == 0
    path = capsys.readouterr().out.strip()
    w = load_world(path)
    src = OccupancyGrid.from_map_server(default_map_path())
    assert w.grid.shape == src.shape and (w.grid.data[1:-1, 1:-1] == src.data[1:-1, 1:-1]).all()  # (its edge: walls)
    assert "from map.yaml (seed 3)" in open(path).readline()
