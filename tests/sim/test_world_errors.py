"""Malformed world files through ``mission world validate``: exit 2, one line naming file and key.

Every case starts from the small valid world of conftest (a 4 m x 3 m room, inline grid; inner
wall surfaces at x = +-1.9 and y = +-1.4), breaks one thing, and checks the one error line: it
names the world file, the key path (``rings[1].colour``) and what was expected, with no traceback.
"""

from __future__ import annotations

import copy

import pytest
import yaml

from mission.cli import main
from navigation.grid import OccupancyGrid

from conftest import SMALL_WORLD


def _room_grid() -> OccupancyGrid:
    g = SMALL_WORLD["grid"]
    return OccupancyGrid.from_rows(g["rows"], resolution=g["resolution"], origin=tuple(g["origin"]))


def use_map(doc: dict, tmp_path, *, image: bytes | None = None, image_name: str = "room.pgm",
            map_yaml: str | None = None) -> dict:
    """Replace the inline grid by a map_server map in tmp_path (the same room unless given)."""
    grid = _room_grid()
    if image is None:
        grid.to_pgm(tmp_path / image_name)
    else:
        (tmp_path / image_name).write_bytes(image)
    text = grid.map_server_yaml(image_name) if map_yaml is None else map_yaml
    (tmp_path / "room.map.yaml").write_text(text)
    del doc["grid"]
    doc["map"] = "room.map.yaml"
    return doc


def _set(doc, path: str, value):
    """Set ``doc[...]`` by a dotted path with list indices: ``people.1.face``."""
    *head, last = path.split(".")
    node = doc
    for k in head:
        node = node[int(k)] if k.isdigit() else node[k]
    node[int(last) if last.isdigit() else last] = value
    return doc


def _del(doc, path: str):
    *head, last = path.split(".")
    node = doc
    for k in head:
        node = node[int(k)] if k.isdigit() else node[k]
    del node[int(last) if last.isdigit() else last]
    return doc


def _rows_with(change) -> str:
    lines = SMALL_WORLD["grid"]["rows"].splitlines()
    change(lines)
    return "\n".join(lines) + "\n"


def _bad_char(lines):
    lines[4] = lines[4][:6] + "x" + lines[4][7:]


def _ragged(lines):
    lines[4] = lines[4][:-1]


SECOND_GARGAMEL = {"name": "azrael", "face": 5, "at": {"x": 1.7, "y": -0.5}, "role": "gargamel",
                   "prefers": {"hair_length": "short", "hair_colour": "bright"}}

# (id, mutation(doc, tmp_path) -> doc or raw YAML text, key paths the line must name (each followed
# by ': '), phrases the line must contain)
CASES = [
    # --- structure: missing, wrong type, unknown keys
    ("missing-top-key", lambda d, t: _del(d, "robot"), ["robot"], ["missing required key"]),
    ("missing-nested-key", lambda d, t: _del(d, "people.1.favourite_colour"), ["people[1].favourite_colour"],
     ["missing required key"]),
    ("missing-at", lambda d, t: _del(d, "rings.0.at"), ["rings[0].at"], ["missing required key"]),
    ("people-not-a-list", lambda d, t: _set(d, "people", "anna"), ["people"], ["expected a list"]),
    ("person-not-a-mapping", lambda d, t: _set(d, "people.2", "berta"), ["people[2]"], ["expected a mapping"]),
    ("at-not-a-mapping", lambda d, t: _set(d, "rings.0.at", [1.0, -1.2]), ["rings[0].at"], ["expected a mapping"]),
    ("x-is-a-string", lambda d, t: _set(d, "cylinders.1.at.x", "0.5"), ["cylinders[1].at.x"], ["expected a number"]),
    ("name-not-a-string", lambda d, t: _set(d, "name", ["a", "b"]), ["name"], ["expected a string"]),
    ("unknown-top-key", lambda d, t: _set(d, "colour", "green"), ["colour"], ["unknown key", "expected one of"]),
    ("unknown-nested-key", lambda d, t: _set(d, "cylinders.0.radius_m", 0.1), ["cylinders[0].radius_m"],
     ["unknown key", "radius"]),
    ("unknown-key-in-at", lambda d, t: _set(d, "people.1.at.z", 0.3), ["people[1].at.z"], ["unknown key"]),
    ("woman-with-prefers", lambda d, t: _set(d, "people.1.prefers", {"hair_length": "long", "hair_colour": "dark"}),
     ["people[1].prefers"], ["unknown key"]),
    ("empty-file", lambda d, t: "", [], ["expected a mapping"]),
    ("top-level-list", lambda d, t: "- format: 1\n- name: x\n", [], ["expected a mapping", "a list"]),
    # --- values
    ("bad-colour", lambda d, t: _set(d, "rings.1.colour", "purple"), ["rings[1].colour"],
     ["expected one of black, white, red, green, blue, yellow", "'purple'"]),
    ("bad-favourite-colour", lambda d, t: _set(d, "people.1.favourite_colour", "Green"),
     ["people[1].favourite_colour"], ["expected one of"]),
    ("bad-hair-length", lambda d, t: _set(d, "people.2.hair.length", "medium"), ["people[2].hair.length"],
     ["expected one of short, long"]),
    ("bad-role", lambda d, t: _set(d, "people.1.role", "man"), ["people[1].role"], ["expected one of gargamel, woman"]),
    ("will-marry-string", lambda d, t: _set(d, "people.1.will_marry", "yes"), ["people[1].will_marry"],
     ["expected true or false"]),
    ("face-out-of-range", lambda d, t: _set(d, "people.1.face", 100), ["people[1].face"], ["0..99", "100"]),
    ("face-negative", lambda d, t: _set(d, "people.0.face", -1), ["people[0].face"], ["0..99"]),
    ("face-not-integer", lambda d, t: _set(d, "people.1.face", 3.5), ["people[1].face"], ["expected an integer"]),
    ("face-string", lambda d, t: _set(d, "people.1.face", "12"), ["people[1].face"], ["expected an integer"]),
    ("face-boolean", lambda d, t: _set(d, "people.1.face", True), ["people[1].face"], ["expected an integer"]),
    ("format-2", lambda d, t: _set(d, "format", 2), ["format"], ["expected 1", "got 2"]),
    ("format-string", lambda d, t: _set(d, "format", "1"), ["format"], ["expected 1"]),
    ("negative-time-budget", lambda d, t: _set(d, "time_budget", -10), ["time_budget"], ["expected a number > 0"]),
    ("zero-wall-height", lambda d, t: _set(d, "wall_height", 0), ["wall_height"], ["expected a number > 0"]),
    ("boolean-wall-height", lambda d, t: _set(d, "wall_height", True), ["wall_height"],
     ["expected a number", "boolean"]),
    ("boolean-yaw", lambda d, t: _set(d, "robot.start.yaw", False), ["robot.start.yaw"], ["expected a number"]),
    ("nan-height", lambda d, t: _set(d, "rings.0.height", float("nan")), ["rings[0].height"], ["finite number"]),
    ("huge-integer", lambda d, t: _set(d, "cylinders.0.at.y", 10 ** 400), ["cylinders[0].at.y"], ["finite number"]),
    ("ring-too-high", lambda d, t: _set(d, "rings.0.height", 3.0), ["rings[0].height"], ["expected a number <= 0.8"]),
    ("cylinder-radius-too-small", lambda d, t: _set(d, "cylinders.0.radius", 0.01), ["cylinders[0].radius"],
     [">= 0.05"]),
    # --- people rules
    ("duplicate-names", lambda d, t: _set(d, "people.2.name", "anna"), ["people[2].name"], ["duplicate", "'anna'"]),
    ("bad-name-characters", lambda d, t: _set(d, "people.1.name", "Anna Lee"), ["people[1].name"],
     ["a-z, 0-9", "'Anna Lee'"]),
    ("empty-name", lambda d, t: _set(d, "people.1.name", ""), ["people[1].name"], ["a-z, 0-9"]),
    ("two-gargamels", lambda d, t: d["people"].append(copy.deepcopy(SECOND_GARGAMEL)) or d, ["people[3].role"],
     ["exactly one person with role gargamel", "found 2"]),
    ("no-gargamel", lambda d, t: _del(d, "people.0"), ["people"], ["exactly one person with role gargamel", "found 0"]),
    ("no-people", lambda d, t: _set(d, "people", []), ["people"], ["exactly one person with role gargamel"]),
    ("approves-unknown-woman", lambda d, t: _set(d, "people.0.approves", ["anna", "zelda"]),
     ["people[0].approves[1]"], ["expected the name of a woman", "'zelda'"]),
    ("approves-not-a-list", lambda d, t: _set(d, "people.0.approves", "anna"), ["people[0].approves"],
     ["expected a list of names"]),
    ("approves-gargamel", lambda d, t: _set(d, "people.0.approves", ["gargamel"]), ["people[0].approves[0]"],
     ["expected the name of a woman"]),
    # --- geometry
    ("object-inside-wall", lambda d, t: _set(d, "rings.0.at", {"x": 1.0, "y": -1.45}), ["rings[0].at"],
     ["expected a point in free space", "inside a wall"]),
    ("object-outside-map", lambda d, t: _set(d, "people.1.at", {"x": -2.5, "y": 0.3}), ["people[1].at"],
     ["expected a point in free space", "outside the map"]),
    ("cylinder-inside-wall", lambda d, t: _set(d, "cylinders.1.at", {"x": 1.95, "y": 0.0}), ["cylinders[1].at"],
     ["inside a wall"]),
    ("start-outside-map", lambda d, t: _set(d, "robot.start", {"x": 5.0, "y": 0.0}), ["robot.start"],
     ["outside the map"]),
    ("start-against-wall", lambda d, t: _set(d, "robot.start", {"x": -1.8, "y": -0.6}), ["robot.start"],
     ["room for the robot"]),
    ("guess-inside-wall", lambda d, t: _set(d, "robot.initial_guess", {"x": -1.95, "y": 0.0}),
     ["robot.initial_guess"], ["inside a wall"]),
    ("face-far-from-wall", lambda d, t: _set(d, "people.2.at", {"x": -0.3, "y": 0.0}), ["people[2].at"],
     ["expected a wall within 1 m", "1.40 m away"]),
    ("ring-far-from-wall", lambda d, t: _set(d, "rings.1.at", {"x": -0.3, "y": 0.1}), ["rings[1].at"],
     ["expected a wall within 1 m"]),
    ("poster-far-from-wall", lambda d, t: _set(d, "posters.0.at", {"x": -0.3, "y": -0.1}), ["posters[0].at"],
     ["expected a wall within 1 m"]),
    ("poster-overlaps-face", lambda d, t: _set(d, "posters.0.at", {"x": 0.1, "y": 1.2}), ["posters[0].at"],
     ["overlaps people[0]", "must not overlap"]),
    ("ring-overlaps-face", lambda d, t: _set(d, "rings.1.at", {"x": 0.05, "y": 1.3}), ["rings[1].at"],
     ["overlaps people[0]"]),
    ("cylinder-near-wall", lambda d, t: _set(d, "cylinders.0.at", {"x": 1.5, "y": -0.4}), ["cylinders[0].at"],
     ["at least 0.5 m of passage", "walls"]),
    ("cylinders-too-close", lambda d, t: _set(d, "cylinders.1.at", {"x": 0.5, "y": 0.2}), ["cylinders[1].at"],
     ["at least 0.5 m of passage to cylinders[0]"]),
    ("cylinder-on-start", lambda d, t: _set(d, "cylinders.0.at", {"x": -0.7, "y": -0.5}), ["cylinders[0].at"],
     ["clear of the robot's start"]),
    # --- posters
    ("poster-nonface-out-of-range", lambda d, t: _set(d, "posters.0.image", "nonface:100"), ["posters[0].image"],
     ["expected nonface:<0..99>"]),
    ("poster-ring-bad-colour", lambda d, t: _set(d, "posters.1.image", "ring:purple"), ["posters[1].image"],
     ["expected ring:<colour>"]),
    ("poster-unknown-scheme", lambda d, t: _set(d, "posters.0.image", "face:3"), ["posters[0].image"],
     ["expected nonface:<i>, ring:<colour> or a path to a PNG"]),
    ("poster-png-missing", lambda d, t: _set(d, "posters.0.image", "missing.png"), ["posters[0].image"],
     ["poster image not found", "missing.png"]),
    ("poster-png-corrupt", lambda d, t: (t / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really") and
     _set(d, "posters.0.image", "bad.png"), ["posters[0].image"], ["not a readable PNG image"]),
    ("poster-image-not-string", lambda d, t: _set(d, "posters.0.image", 7), ["posters[0].image"],
     ["expected a string"]),
    # --- inline grid
    ("both-map-and-grid", lambda d, t: _set(d, "map", "room.map.yaml"), ["map"],
     ["exactly one of 'map'", "'grid'", "got both"]),
    ("neither-map-nor-grid", lambda d, t: _del(d, "grid"), ["map"], ["exactly one of 'map'", "got neither"]),
    ("grid-bad-character", lambda d, t: _set(d, "grid.rows", _rows_with(_bad_char)), ["grid.rows"],
     ["row 5, column 7", "unexpected 'x'", "expected '#', '.' or '?'"]),
    ("grid-ragged-rows", lambda d, t: _set(d, "grid.rows", _rows_with(_ragged)), ["grid.rows"],
     ["row 5 has 79 cells, expected 80"]),
    ("grid-empty-rows", lambda d, t: _set(d, "grid.rows", "\n\n"), ["grid.rows"], ["at least one row"]),
    ("grid-rows-not-text", lambda d, t: _set(d, "grid.rows", ["####", "#..#"]), ["grid.rows"], ["expected a string"]),
    ("grid-zero-resolution", lambda d, t: _set(d, "grid.resolution", 0), ["grid.resolution"], ["> 0"]),
    ("grid-short-origin", lambda d, t: _set(d, "grid.origin", [0.0, 0.0]), ["grid.origin"], ["expected [x, y, yaw]"]),
    ("grid-missing-resolution", lambda d, t: _del(d, "grid.resolution"), ["grid.resolution"], ["missing required key"]),
    # --- map_server maps
    ("map-file-missing", lambda d, t: _set(_del(d, "grid"), "map", "nowhere.yaml"), ["map"], ["nowhere.yaml", "map file not found"]),
    ("map-image-missing", lambda d, t: use_map(d, t, map_yaml="image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"),
     ["map", "image"], ["gone.pgm", "map image not found"]),
    ("map-missing-resolution", lambda d, t: use_map(d, t, map_yaml="image: room.pgm\norigin: [-2.0, -1.5, 0.0]\n"),
     ["map", "resolution"], ["room.map.yaml", "missing required key"]),
    ("map-resolution-string", lambda d, t: use_map(d, t, map_yaml="image: room.pgm\nresolution: fine\norigin: [0, 0, 0]\n"),
     ["map", "resolution"], ["expected a number"]),
    ("map-unknown-key", lambda d, t: use_map(d, t, map_yaml="image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nscale: 2\n"),
     ["map", "scale"], ["unknown key"]),
    ("map-bad-negate", lambda d, t: use_map(d, t, map_yaml="image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n"),
     ["map", "negate"], ["expected 0 or 1"]),
    ("map-thresholds-swapped", lambda d, t: use_map(d, t, map_yaml="image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                                                    "occupied_thresh: 0.1\nfree_thresh: 0.6\n"),
     ["map", "free_thresh"], ["free_thresh < occupied_thresh"]),
    ("map-yaml-syntax", lambda d, t: use_map(d, t, map_yaml="image: [room.pgm\nresolution: 0.05\n"),
     ["map"], ["room.map.yaml", "not valid YAML"]),
    ("map-yaml-binary", lambda d, t: use_map(d, t, map_yaml="") and
     (t / "room.map.yaml").write_bytes(b"\xff\xfe\x00\x81garbage") and d, ["map"], ["room.map.yaml", "binary"]),
    ("pgm-truncated-pixels", lambda d, t: use_map(d, t, image=b"P5\n80 60\n255\n" + bytes(1000)),
     ["map", "image"], ["room.pgm", "corrupt PGM", "expected 4800 bytes", "found 1000"]),
    ("pgm-bad-header", lambda d, t: use_map(d, t, image=b"P5\n80 sixty\n255\n" + bytes(4800)),
     ["map", "image"], ["room.pgm", "corrupt PGM header", "integers"]),
    ("pgm-zero-maxval", lambda d, t: use_map(d, t, image=b"P5\n80 60\n0\n" + bytes(4800)),
     ["map", "image"], ["corrupt PGM header", "maxval 0"]),
    ("pgm-header-cut-short", lambda d, t: use_map(d, t, image=b"P5\n80 "), ["map", "image"], ["corrupt PGM header"]),
    ("pgm-p2-too-few-values", lambda d, t: use_map(d, t, image=b"P2\n80 60\n255\n" + b"254 " * 100),
     ["map", "image"], ["corrupt PGM", "expected 4800 pixel values, found 100"]),
    ("pgm-p2-non-integer", lambda d, t: use_map(d, t, image=b"P2\n4 1\n255\n1 2 x 4\n"),
     ["map", "image"], ["non-integer pixel values"]),
    ("map-image-empty", lambda d, t: use_map(d, t, image=b""), ["map", "image"], ["room.pgm", "empty"]),
    ("map-image-garbage", lambda d, t: use_map(d, t, image=b"\x89PNG\r\n\x1a\n\x00\x00\x00\xffIHDRjunk",
                                              image_name="room.png",
                                              map_yaml="image: room.png\nresolution: 0.05\norigin: [0, 0, 0]\n"),
     ["map", "image"], ["room.png", "not a readable PGM or PNG image"]),
    # --- YAML itself
    ("invalid-yaml", lambda d, t: "format: 1\nname: [unclosed\nrobot: {start: {x: 0, y: 0}}\n", [],
     ["not valid YAML", "line"]),
    ("yaml-tab-indent", lambda d, t: "format: 1\nrobot:\n\tstart: {x: 0, y: 0}\n", [], ["not valid YAML"]),
]


@pytest.mark.parametrize("case_id, mutate, keys, phrases", CASES, ids=[c[0] for c in CASES])
def test_malformed_world_is_one_line_exit_2(case_id, mutate, keys, phrases, world_doc, write_world, tmp_path, capsys):
    doc = mutate(world_doc, tmp_path)
    path = write_world(doc)
    rc = main(["world", "validate", str(path)])
    out, err = capsys.readouterr()
    assert "Traceback" not in err + out
    assert rc == 2, f"exit status {rc}, stderr {err!r}"
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one stderr line, got {lines!r}"
    line = lines[0]
    assert line.startswith("mission: error: ")
    assert f"{path}: " in line, f"the line does not name the world file: {line}"
    for key in keys:
        assert f" {key}: " in line, f"the line does not name key path {key!r}: {line}"
    for phrase in phrases:
        assert phrase in line, f"{phrase!r} not in: {line}"
    assert out == ""


def test_cases_are_many_and_distinct():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids)) and len(ids) >= 20


def test_valid_world_passes(world_doc, write_world, capsys):
    path = write_world(world_doc)
    rc = main(["world", "validate", str(path)])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert err == ""
    assert out.strip() == f"{path}: valid (80x60 cells at 0.05 m; 3 people, 2 rings, 2 cylinders, 2 posters)"


def test_valid_world_with_map_server_map_passes(world_doc, write_world, tmp_path, capsys):
    path = write_world(use_map(world_doc, tmp_path))
    assert main(["world", "validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "valid (80x60 cells" in out


def test_valid_world_with_png_poster_passes(world_doc, write_world, tmp_path, capsys):
    import cv2
    import numpy as np

    cv2.imwrite(str(tmp_path / "poster.png"), np.full((32, 32, 3), 128, np.uint8))
    world_doc["posters"][0]["image"] = "poster.png"
    assert main(["world", "validate", str(write_world(world_doc))]) == 0
    assert capsys.readouterr().err == ""


def test_missing_world_file_and_directory(tmp_path, capsys):
    assert main(["world", "validate", str(tmp_path / "nope.yaml")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "nope.yaml: world file not found" in err[0]
    assert main(["world", "validate", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "expected a world file, got a directory" in err[0]


def test_world_file_not_utf8(tmp_path, capsys):
    path = tmp_path / "world.yaml"
    path.write_bytes(b"format: 1\nname: \xff\xfe\n")
    assert main(["world", "validate", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and str(path) in err[0] and "cannot read world file" in err[0]


def test_valid_world_story_without_solution_still_validates(world_doc, write_world, capsys):
    """Validity is not solvability: nobody willing to marry is still a valid world."""
    for p in world_doc["people"][1:]:
        p["will_marry"] = False
    assert main(["world", "validate", str(write_world(world_doc))]) == 0
    capsys.readouterr()


def test_yaml_round_trip_of_small_world_is_stable(world_doc):
    assert yaml.safe_load(yaml.safe_dump(world_doc)) == world_doc
