"""Reachability in ``mission world check`` / ``validate`` (issue 26): an inner room behind a door
too narrow for the robot, the bundled and example worlds, generated seeds, the generator's accept
hook, the mission's give-up reason, and agreement with the planner on the shared maps."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mission.cli import main
from mission.reachability import check_reachability, story_reachable, world_services
from story.people import could_not_ask
from navigation.errors import PlanningError
from sim.solvability import check_story
from sim.world_file import load_world
from tests.mission.reach_worlds import write_inner_room_world

ROOT = Path(__file__).resolve().parents[2]
SHARED_MAPS = Path("/work/shared/maps") if Path("/work/shared/maps").is_dir() else ROOT.parent / "shared" / "maps"


@pytest.fixture
def narrow(tmp_path):
    return write_inner_room_world(tmp_path / "narrow.yaml", door=0.30)


@pytest.fixture
def wide(tmp_path):
    return write_inner_room_world(tmp_path / "wide.yaml", door=0.60)


def test_the_woman_behind_a_narrow_door_is_unreachable_and_the_world_unsolvable(narrow):
    world = load_world(narrow)
    reach = check_reachability(world)
    bad = reach.unreachable()
    assert set(bad) == {"people[1]", "rings[0]", "cylinders[0]"}  # ana, her green ring and well, inside
    assert bad["people[1]"].startswith("ana's face at (4.80, 2.00): no reachable pose in front (")
    assert "narrows to 0.30 m < robot 0.36 m" in bad["people[1]"]
    assert bad["rings[0]"].startswith("the green ring at (4.00, 0.20): no reachable pick pose (")
    assert bad["cylinders[0]"].startswith("the green well at (4.00, 3.00): no reachable toss pose (")
    # the story without reachability has ana as its solution; with it, none
    assert check_story(world).solutions == ("ana",)
    story = check_story(world, unreachable=bad)
    assert not story.solvable and story.reason == bad["people[1]"]
    assert story.woman("ana").reachable is False
    assert story_reachable(world) == f"unreachable: {bad['people[1]']}"


def test_widening_the_door_to_0_6_m_makes_it_solvable(wide):
    world = load_world(wide)
    reach = check_reachability(world)
    assert reach.unreachable() == {} and reach.start_ok
    assert all(o.reachable for o in reach.objects)
    assert check_story(world, unreachable=reach.unreachable()).solutions == ("ana",)
    assert story_reachable(world) is None


def test_cli_check_text_json_and_exit_codes(narrow, wide, capsys):
    assert main(["world", "check", str(narrow)]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("no solution: ana's face at (4.80, 2.00): no reachable pose in front")
    assert "unreachable (3 of 7 objects):" in out
    assert main(["world", "check", str(narrow), "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["solvable"] is False
    objs = {o["key"]: o for o in d["reachability"]["objects"]}
    assert objs["people[1]"]["reachable"] == [] and objs["people[1]"]["candidates"] > 0
    assert objs["people[2]"]["ok"] and len(objs["people[2]"]["reachable"]) > 0  # berta, outside
    assert {w["name"]: w["reachable"] for w in d["women"]} == {"ana": False, "berta": True}
    assert main(["world", "check", str(wide)]) == 0
    assert "reachable: all 7 faces, rings and wells" in capsys.readouterr().out


def test_cli_validate_warns_but_passes(narrow, wide, capsys):
    assert main(["world", "validate", str(narrow)]) == 0
    cap = capsys.readouterr()
    assert "valid" in cap.out
    warn = [line for line in cap.err.splitlines() if line.startswith("mission: warning: ")]
    assert len(warn) == 3 and "ana's face at (4.80, 2.00): no reachable pose in front" in warn[0]
    assert main(["world", "validate", str(narrow), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["warnings"]) == 3
    assert main(["world", "validate", str(wide)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert main(["world", "check", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mission: error: ") and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: 1\nname: x\n")
    assert main(["world", "check", str(bad), "--json"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mission: error: ") and len(err.strip().splitlines()) == 1


def test_a_start_against_a_wall_reaches_nothing(wide):
    from dataclasses import replace

    # validation refuses such a start (less than the robot radius from a wall): built in memory
    reach = check_reachability(replace(load_world(wide), start=(0.2, 1.0, 0.0), _cache={}))
    assert not reach.start_ok and len(reach.unreachable()) == len(reach.objects)
    assert "is within the robot radius" in next(iter(reach.unreachable().values()))


def test_bundled_and_example_worlds_still_solvable():
    paths = ["default"] + sorted(str(p) for p in (ROOT / "worlds").glob("*/world.yaml"))
    for p in paths:
        from mission.commands.common import load_world_arg

        world = load_world_arg(p)
        reach = check_reachability(world)
        assert reach.unreachable() == {}, p
        assert check_story(world, unreachable=reach.unreachable()).solvable, p


@pytest.mark.parametrize("seed", [1, 2, 3, 50, 123, 200])
def test_generated_worlds_still_solvable(seed, tmp_path):
    from sim.generator import generate_world

    world = load_world(generate_world(seed, tmp_path))
    assert story_reachable(world) is None
    assert check_reachability(world).unreachable() == {}


def test_the_generator_redraws_a_rejected_world_and_keeps_accepted_ones(tmp_path):
    from sim.generator import generate_world

    plain = generate_world(5, tmp_path / "plain")
    hooked = generate_world(5, tmp_path / "hooked", accept=lambda w: None)
    assert plain.read_bytes() == hooked.read_bytes()  # an accepting hook changes nothing
    seen = []

    def once(w):  # rejects the first world: the next draw is written
        seen.append(w.name)
        return "rejected" if len(seen) == 1 else None

    redrawn = generate_world(5, tmp_path / "redrawn", accept=once)
    assert len(seen) == 2 and redrawn.read_bytes() != plain.read_bytes()


def test_the_mission_names_an_unreachable_woman_as_the_check_does():
    face = SimpleNamespace(identity="ana", position=(-0.3, 0.4, 0.35))
    bb = SimpleNamespace(get=lambda key: [face])
    reason = "tried 9 times in 3 rounds: no path to any of 13 candidate poses x9"
    assert could_not_ask(bb, "ana", reason) == (
        "ana's face at (-0.30, 0.40): no reachable pose in front (could not ask her: " + reason + ")")
    other = "tried 9 times in 3 rounds: not heard x6, no path to any of 13 candidate poses x3"
    assert could_not_ask(bb, "ana", other) == f"could not ask her ({other})"


# ------------------------------------------------------------------ the shared maps: the planner agrees


def _planner_agrees(world):
    """(reachable objects with a plan, reachable without, unreachable without a plan, unreachable with)."""
    services = world_services(world)
    planner = services.planner("grid")
    reach = check_reachability(world)
    counts = [0, 0, 0, 0]
    for o in reach.objects:
        if o.ok:
            try:
                planner.plan(reach.start, o.reachable[0])
                counts[0] += 1
            except PlanningError:
                counts[1] += 1
        else:
            planned = False
            for p in o.candidates:
                try:
                    planner.plan(reach.start, p)
                    planned = True
                    break
                except PlanningError:
                    pass
            counts[3 if planned else 2] += 1
    return counts


def _cut_off_spots(world, n: int, rng):
    """Up to ``n`` points near a wall in free space the robot cannot reach from its start (another
    room of the map), for faces moved there."""
    from scipy import ndimage

    services = world_services(world)
    cm = services.costmap()
    g = cm.grid
    labels, _ = ndimage.label(cm.cost < 253)
    sr, sc = g.world_to_cell(world.start[0], world.start[1])
    other = (labels > 0) & (labels != labels[sr, sc]) & (cm.distance <= 0.3)
    rr, cc = np.nonzero(other)
    if len(rr) == 0:
        return []
    pick = rng.choice(len(rr), size=min(n, len(rr)), replace=False)
    xs, ys = g.cell_to_world(rr[pick], cc[pick])
    return list(zip(np.atleast_1d(xs).tolist(), np.atleast_1d(ys).tolist()))


@pytest.mark.skipif(not SHARED_MAPS.is_dir(), reason="../shared/maps is absent")
@pytest.mark.parametrize("stem,seed", [("lse_arena", 1), ("turtlebot3_world", 2), ("willow_garage", 3)])
def test_on_shared_maps_the_planner_agrees(stem, seed, tmp_path):
    from dataclasses import replace

    from sim.generator import generate_map_world

    try:
        r = generate_map_world(SHARED_MAPS / f"{stem}.yaml", seed, tmp_path)
    except Exception as exc:  # a map too small for the story: nothing to compare
        pytest.skip(f"{stem}: {exc}")
    world = load_world(r.path)
    ok, ok_noplan, bad, bad_plan = _planner_agrees(world)
    assert ok_noplan == 0 and bad_plan == 0 and ok > 0
    # faces moved into parts of the map the robot cannot reach: the check and the planner agree
    spots = _cut_off_spots(world, 3, np.random.default_rng(seed))
    if spots:
        people = tuple(replace(p, at=spot) for p, spot in zip(world.people, spots)) + world.people[len(spots):]
        moved = replace(world, people=people, _cache={})
        ok, ok_noplan, bad, bad_plan = _planner_agrees(moved)
        assert ok_noplan == 0 and bad_plan == 0
        assert bad >= 1
