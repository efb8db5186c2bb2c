"""check_story on tiny hand-built worlds: one world per branch of the story, and the CLI's exit codes."""

from __future__ import annotations

import json

import pytest

from mission.cli import main
from sim.assets import default_world_path
from sim.solvability import check_story
from sim.world_file import load_world

# a 4 m x 4 m box at 0.1 m per cell: walls are the border cells
ROWS = "\n".join(["#" * 40] + ["#" + "." * 38 + "#"] * 38 + ["#" * 40])
FACE_SPOTS = [(0.3, 2.0), (3.7, 1.0), (3.7, 2.5), (2.0, 3.7), (1.0, 3.7), (3.0, 3.7)]
RING_SPOTS = [(1.0, 0.3), (2.0, 0.3), (3.0, 0.3)]
WELL_SPOTS = [(1.4, 1.8), (2.6, 1.8)]


def write_world(tmp_path, *, prefers=("long", "dark"), approves=None, women, rings=("green",), wells=("green",)):
    """women: (name, (length, colour), favourite_colour, will_marry)."""
    lines = ["format: 1", "name: tiny", "grid:", "  resolution: 0.1", "  origin: [0.0, 0.0, 0.0]", "  rows: |"]
    lines += ["    " + r for r in ROWS.splitlines()]
    lines += ["robot:", "  start: {x: 2.0, y: 0.9, yaw: 0.0}", "people:",
              "  - name: gargamel", "    face: 0", f"    at: {{x: {FACE_SPOTS[0][0]}, y: {FACE_SPOTS[0][1]}}}",
              "    role: gargamel", f"    prefers: {{hair_length: {prefers[0]}, hair_colour: {prefers[1]}}}"]
    if approves is not None:
        lines.append(f"    approves: [{', '.join(approves)}]")
    for i, (name, hair, fav, willing) in enumerate(women, start=1):
        x, y = FACE_SPOTS[i]
        lines += [f"  - name: {name}", f"    face: {i}", f"    at: {{x: {x}, y: {y}}}",
                  f"    hair: {{length: {hair[0]}, colour: {hair[1]}}}", f"    favourite_colour: {fav}",
                  f"    will_marry: {'true' if willing else 'false'}"]
    lines.append("rings:" if rings else "rings: []")
    for c, (x, y) in zip(rings, RING_SPOTS):
        lines += [f"  - colour: {c}", f"    at: {{x: {x}, y: {y}}}"]
    lines.append("cylinders:" if wells else "cylinders: []")
    for c, (x, y) in zip(wells, WELL_SPOTS):
        lines += [f"  - colour: {c}", f"    at: {{x: {x}, y: {y}}}"]
    path = tmp_path / "world.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


ANNA = ("anna", ("long", "dark"), "green", True)


def test_solvable(tmp_path):
    world = load_world(write_world(tmp_path, women=[ANNA, ("berta", ("short", "dark"), "green", True)]))
    result = check_story(world)
    assert result.solvable
    assert result.solutions == ("anna",)
    assert result.reason is None
    assert result.reasons == (("berta", "hair does not match"),)
    assert result.summary().splitlines()[0] == "solvable: anna (green)"


def test_nobody_willing(tmp_path):
    world = load_world(write_world(tmp_path, women=[("anna", ("long", "dark"), "green", False)]))
    result = check_story(world)
    assert not result.solvable and result.solutions == ()
    assert result.reason_for("anna") == "refuses"
    assert result.reason == "no willing woman"
    assert result.summary().splitlines()[0] == "no solution: no willing woman"


def test_no_ring_of_her_colour(tmp_path):
    world = load_world(write_world(tmp_path, women=[ANNA], rings=("red", "blue"), wells=("green",)))
    result = check_story(world)
    assert not result.solvable
    assert result.reason_for("anna") == "no ring of colour green in the arena"
    assert result.reason == "no ring of colour green in the arena"
    assert result.woman("anna").has_well and not result.woman("anna").has_ring


def test_no_well_of_her_colour(tmp_path):
    world = load_world(write_world(tmp_path, women=[ANNA], rings=("green",), wells=("red", "blue")))
    result = check_story(world)
    assert not result.solvable
    assert result.reason_for("anna") == "no well of colour green in the arena"
    assert result.summary().splitlines()[0] == "no solution: no well of colour green in the arena"


def test_hair_mismatch(tmp_path):
    women = [("anna", ("short", "dark"), "green", True), ("berta", ("long", "bright"), "green", True)]
    result = check_story(load_world(write_world(tmp_path, women=women)))
    assert not result.solvable
    assert result.reason_for("anna") == "hair does not match"
    assert result.reason_for("berta") == "hair does not match"
    assert result.reason.startswith("no woman matches")


def test_approves_list_excludes_the_only_match(tmp_path):
    women = [ANNA, ("berta", ("short", "bright"), "green", True)]
    result = check_story(load_world(write_world(tmp_path, women=women, approves=["berta"])))
    assert not result.solvable
    assert result.reason_for("anna") == "not approved by gargamel"
    assert result.reason == "gargamel approves none of the matching women"
    # with an approves list that names her, she is the solution again
    assert check_story(load_world(write_world(tmp_path, women=women, approves=["anna"]))).solutions == ("anna",)


def test_several_solutions_and_json(tmp_path):
    women = [ANNA, ("cilka", ("long", "dark"), "red", True), ("dora", ("long", "dark"), "red", False)]
    result = check_story(load_world(write_world(tmp_path, women=women, rings=("green", "red"), wells=("red", "green"))))
    assert result.solutions == ("anna", "cilka")
    assert result.summary().splitlines()[0] == "solvable: anna (green), cilka (red)"
    d = json.loads(json.dumps(result.to_dict()))
    assert d["solvable"] is True
    assert [s["name"] for s in d["solutions"]] == ["anna", "cilka"]
    assert {w["name"]: w["reason"] for w in d["women"]} == {"anna": None, "cilka": None, "dora": "refuses"}


def test_cli_check_exit_codes(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    good = write_world(tmp_path / "a", women=[ANNA])
    assert main(["world", "check", str(good)]) == 0
    assert capsys.readouterr().out.startswith("solvable: anna (green)")
    (tmp_path / "b").mkdir()
    bad = write_world(tmp_path / "b", women=[("anna", ("long", "dark"), "green", False)])
    assert main(["world", "check", str(bad), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["solvable"] is False and out["reason"] == "no willing woman"
    assert main(["world", "check", str(tmp_path / "missing.yaml")]) == 2


def test_default_world_story():
    result = check_story(load_world(default_world_path()))
    assert result.solutions == ("eva",)
    reasons = dict(result.reasons)
    assert reasons["ana"] == "refuses"
    assert reasons["berta"] == "hair does not match"
    assert reasons["cilka"] == "no ring of colour yellow in the arena"
    assert reasons["dora"] == "not approved by gargamel"


@pytest.mark.parametrize("arg", ["default", str(default_world_path())])
def test_cli_default_world(arg, capsys):
    assert main(["world", "validate", arg]) == 0
    assert main(["world", "check", arg]) == 0
    assert "solvable: eva (green)" in capsys.readouterr().out
