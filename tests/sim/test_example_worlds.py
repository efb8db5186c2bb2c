"""The hand-drawn example arenas in worlds/: every one loads, is valid, and its story has a solution.

Fast (no missions, no simulator): loading, the format's validity rules, the story check, the CLI's
``world validate`` and ``world check`` exit codes, the brief's cast rules, and that the world files
are what ``worlds/make_worlds.py`` writes (so the script and its outputs do not drift apart).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from mission.cli import main
from robot_api.messages import COLOURS
from sim.solvability import check_story
from sim.world import N_FACES
from sim.world_file import load_world, validate_world

WORLDS_DIR = Path(__file__).resolve().parents[2] / "worlds"
WORLD_FILES = sorted(WORLDS_DIR.glob("*/world.yaml"))
IDS = [p.parent.name for p in WORLD_FILES]


def test_there_are_example_worlds():
    assert len(WORLD_FILES) >= 5, f"expected at least 5 worlds under {WORLDS_DIR}"


@pytest.fixture(scope="module")
def worlds():
    return {p.parent.name: load_world(p) for p in WORLD_FILES}


@pytest.mark.parametrize("path", WORLD_FILES, ids=IDS)
def test_world_is_valid_and_solvable(path, worlds):
    world = worlds[path.parent.name]
    validate_world(world)  # load_world validates already; explicit, so a failure names the rule
    story = check_story(world)
    assert story.solvable, f"{path}: {story.reason}"


@pytest.mark.parametrize("path", WORLD_FILES, ids=IDS)
def test_cli_validate_and_check_exit_0(path, capsys):
    assert main(["world", "validate", str(path)]) == 0
    assert main(["world", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "valid" in out


@pytest.mark.parametrize("path", WORLD_FILES, ids=IDS)
def test_cast_follows_the_brief(path, worlds):
    """One gargamel who prefers a hair, 4-6 women with distinct faces, and decoys next to the solution."""
    world = worlds[path.parent.name]
    assert world.grid.resolution == pytest.approx(0.05)
    garg = [p for p in world.people if p.role == "gargamel"]
    assert len(garg) == 1 and garg[0].prefers is not None
    women = world.women
    assert 4 <= len(women) <= 6
    faces = [p.face for p in world.people]
    assert len(set(faces)) == len(faces) and all(0 <= f < N_FACES for f in faces)
    story = check_story(world)
    assert story.solvable
    assert any(not w.willing and w.matches for w in story.women), "a matching woman who refuses"
    assert any(not w.matches for w in story.women), "a woman whose hair does not match"
    solution_colours = {story.woman(n).favourite_colour for n in story.solutions}
    assert {r.colour for r in world.rings} - solution_colours, "an extra ring of another colour"
    assert {c.colour for c in world.cylinders} - solution_colours, "an extra well of another colour"
    images = [p.image for p in world.posters]
    assert any(i.startswith("nonface:") for i in images) and any(i.startswith("ring:") for i in images)
    for r in world.rings:
        assert 0.3 <= r.height <= 0.5
        assert world.wall_mount(r.at).wall_distance <= 1.0
    assert all(c.colour in COLOURS for c in world.cylinders)
    dx, dy = world.start[0] - world.initial_guess[0], world.start[1] - world.initial_guess[1]
    assert 0.1 <= (dx * dx + dy * dy) ** 0.5 <= 0.25
    assert world.start[2] != world.initial_guess[2]


def test_world_files_match_their_script():
    """worlds/make_worlds.py writes exactly the committed world files (rerun it after editing)."""
    script = WORLDS_DIR / "make_worlds.py"
    if not script.exists():
        pytest.skip("worlds/make_worlds.py is absent")
    spec = importlib.util.spec_from_file_location("make_worlds", script)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, mod)  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    for make in mod.ARENAS:
        arena = make()
        path = WORLDS_DIR / arena.name / "world.yaml"
        assert path.read_text() == mod.world_text(arena), f"{path} is stale: run python worlds/make_worlds.py"
