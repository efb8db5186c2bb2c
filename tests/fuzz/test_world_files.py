"""World files, fuzzed (see ``tests/fuzz/__init__.py``): mutated, corrupted and random world
documents, broken map files, valid rewritings of valid worlds; then the bugs the fuzz found in
reading world files, as plain tests."""

from __future__ import annotations

import copy
import math
import os
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import event, given, settings
from hypothesis import strategies as st

from mission.cli import main
from sim.assets import default_world_path

from fuzz.harness import FUZZ, PREFIX, SMALL_DOC, assert_clean_error, call, one_error


class Case:
    """One example's scratch directory: a copy of the base world's files (world.yaml and its map)."""

    def __init__(self, folder: Path):
        self.dir = Path(tempfile.mkdtemp(prefix="case-", dir=folder.parent.parent))
        for f in folder.iterdir():
            shutil.copy(f, self.dir / f.name)
        self.world = self.dir / "world.yaml"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        shutil.rmtree(self.dir, ignore_errors=True)


# ------------------------------------------------------------------------------------------ strategies

NAMES = ["gargamel", "anna", "ana", "eva", "berta", "x", "Anna", "anna lee", "", "a/b", "ANNA", "é", "-", "_"]
WORDS = ["default", "map.yaml", "map.pgm", "nope.yaml", "nope.png", "world.yaml", ".", "..", "/", "/dev/null",
         "nonface:7", "nonface:100", "nonface:-1", "nonface:", "ring:red", "ring:purple", "ring:", "face:3",
         "red", "green", "blue", "yellow", "black", "white", "purple", "Green", "gargamel", "woman", "man",
         "long", "short", "dark", "bright", "true", "yes", "no", "null", "~", "1", "0x1F", "1e400", "nan",
         ".inf", "-.inf", "trinary", "raw", "\x00", "a\nb", "\t", " ", "#", "- x", "[", "{", "*a", "&a",
         "!!python/object:os.system", "é", "名前", "\u202e", "a" * 300]
NUMBERS = [0, -1, 1, 2, 100, 99, -0.0, 0.0001, 1e-300, 5e-324, 1e300, -1e300, 10 ** 19, -(10 ** 19), 10 ** 400,
           float("nan"), float("inf"), float("-inf"), 0.5, 3.0, 1000.0, 0.05, 0.18, 0.8, 1.5, 2 ** 63]

scalars = (st.none() | st.booleans() | st.sampled_from(NUMBERS) | st.integers(-10 ** 6, 10 ** 6)
           | st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(WORDS) | st.sampled_from(NAMES)
           | st.text(max_size=12))
keys = st.sampled_from(["x", "y", "yaw", "at", "name", "face", "colour", "image", "height", "radius", "role",
                        "hair", "map", "grid", "rows", "origin", "resolution", "format", "Colour", "colour ",
                        "z", "extra", "a\nb", "", "people", "rings"]) | st.text(max_size=6)
junk = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(keys, c, max_size=4),
                    max_leaves=8)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _parent(doc, path):
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node


def _numeric_variants(v):
    out = [float("nan"), float("inf"), -float("inf"), 10 ** 400, -(10 ** 19), 1e300, -1e300, 1e-300, 0, -1, True]
    if isinstance(v, float) and math.isfinite(v) or isinstance(v, int) and not isinstance(v, bool) and abs(v) < 2 ** 53:
        out += [-v, v * 1000, v / 1000, v + 0.5, int(v) if isinstance(v, float) else float(v), str(v)]
    return out


@st.composite
def edited(draw, text: str) -> str:
    """``text`` with 1 to 3 characters inserted, deleted or replaced (a grid row, a name, a colour)."""
    chars = st.sampled_from("#.?x -_:@/\\\n\t\r\x00é名") | st.characters()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.integers(0, 2))
        if op == 0:
            text = text[:i] + draw(chars) + text[i:]
        elif op == 1:
            text = text[:i] + text[i + 1:]
        else:
            text = text[:i] + draw(chars) + text[i + 1:]
    return text


@st.composite
def mutated_doc(draw, doc):
    """1 to 3 structural mutations of a copy of ``doc`` (any node: delete, replace, retype, ...)."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        if not path:
            if draw(st.integers(0, 9)) == 0:
                doc = draw(junk)
                continue
            op = "add_key"
        else:
            op = draw(st.sampled_from(["delete", "replace", "replace", "retype", "numeric", "dup", "add_key",
                                       "rename", "deep", "swap", "edit", "edit"]))
        if not isinstance(doc, (dict, list)):
            break
        try:
            parent = _parent(doc, path) if path else None
            value = parent[path[-1]] if path else doc
        except (KeyError, IndexError, TypeError):
            continue
        if op == "delete":
            del parent[path[-1]]
        elif op == "replace":
            parent[path[-1]] = draw(junk)
        elif op == "retype":
            parent[path[-1]] = draw(st.sampled_from([[value], {"value": value}, str(value), None, [], {}, "",
                                                     [value, value]]))
        elif op == "numeric":
            parent[path[-1]] = draw(st.sampled_from(_numeric_variants(value)))
        elif op == "dup":
            if isinstance(parent, list):
                parent.append(copy.deepcopy(value))
            elif isinstance(value, list) and value:
                value.append(copy.deepcopy(draw(st.sampled_from(value))))
            else:
                parent[path[-1]] = [value, copy.deepcopy(value)]
        elif op == "add_key":
            if isinstance(value, dict):
                value[draw(keys)] = draw(junk)
            elif isinstance(value, list):
                value.insert(draw(st.integers(0, len(value))), draw(junk))
        elif op == "rename":
            if isinstance(parent, dict):
                new = draw(st.sampled_from([str(path[-1]).upper(), f"{path[-1]}_", f" {path[-1]}", 1, None,
                                            f"{path[-1]}s"]))
                parent[new] = parent.pop(path[-1])
        elif op == "deep":
            nested = value
            for _ in range(draw(st.integers(5, 60))):
                nested = draw(st.sampled_from([[nested], {"k": nested}]))
            parent[path[-1]] = nested
        elif op == "swap" and isinstance(parent, list) and len(parent) > 1:
            parent.reverse()
        elif op == "edit" and isinstance(value, str):  # a few characters of a string changed
            parent[path[-1]] = draw(edited(value))
    return doc


DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's emitter: 10x faster


def dump(doc, **kw) -> str:
    return yaml.dump(doc, Dumper=DUMPER, **{"sort_keys": False, "allow_unicode": True, **kw})


SYNTAX = ["[", "]", "{", "}", ":", "- ", "&a ", "*a", "*zz", "!!binary ", "!!str ", "!!int ", "!!set ", "|", ">",
          "'", '"', "%YAML 1.1\n", "---\n", "...\n", "\t", "#", "@", "`", "? ", ",", "\x00", "\x07", "\ufeff",
          "<<: *a\n", "!!python/name:os.system ", "\r", "\n  ", "\\"]


@st.composite
def corrupted_text(draw, text: str) -> bytes:
    """The text of a world file, broken: truncated, spliced, re-indented, re-encoded, random bytes."""
    raw = text.encode()
    op = draw(st.sampled_from(["truncate", "insert", "insert", "delete", "dup_line", "indent", "bytes",
                               "latin1", "utf16", "empty", "random", "drop_line"]))
    pos = draw(st.integers(0, len(raw)))
    if op == "truncate":
        return raw[:pos]
    if op == "insert":
        piece = draw(st.sampled_from(SYNTAX) | st.text(max_size=4)).encode()
        return raw[:pos] + piece + raw[pos:]
    if op == "delete":
        return raw[:pos] + raw[pos + draw(st.integers(1, 40)):]
    lines = text.splitlines(keepends=True)
    i = draw(st.integers(0, max(len(lines) - 1, 0)))
    if op == "dup_line":
        return "".join(lines[:i + 1] + lines[i:]).encode()
    if op == "drop_line":
        return "".join(lines[:i] + lines[i + 1:]).encode()
    if op == "indent":
        return "".join(lines[:i] + [draw(st.sampled_from(["  ", " ", "\t", "    "])) + lines[i]]
                       + lines[i + 1:]).encode() if lines else raw
    if op == "bytes":
        return raw[:pos] + draw(st.binary(min_size=1, max_size=8)) + raw[pos:]
    if op == "latin1":
        return raw[:pos] + "é\xff".encode("latin-1") + raw[pos:]
    if op == "utf16":
        return text.encode("utf-16")
    if op == "empty":
        return draw(st.sampled_from([b"", b"\n", b"   \n", b"# only a comment\n", b"---\n", b"~\n", b"null\n"]))
    return draw(st.binary(max_size=200))


# yaml documents of any shape (mostly not worlds at all)
any_key = keys | st.integers(-3, 3) | st.booleans() | st.none()
random_yaml = st.recursive(scalars, lambda c: st.lists(c, max_size=5) | st.dictionaries(any_key, c, max_size=5),
                           max_leaves=20)


@st.composite
def world_like(draw):
    """A random document with the top-level keys of a world but random values."""
    top = ["format", "name", "map", "grid", "wall_height", "time_budget", "robot", "people", "rings",
           "cylinders", "posters"]
    chosen = draw(st.lists(st.sampled_from(top), unique=True, max_size=len(top)))
    doc = {k: draw(random_yaml) for k in chosen}
    if draw(st.integers(0, 9)):  # mostly past the first checks, into the rest of the loader
        doc.update(format=1, name=draw(st.text(max_size=8)))
        if draw(st.booleans()):
            doc.update(grid=copy.deepcopy(SMALL_DOC["grid"]))
            doc.pop("map", None)
    return doc


def check_validate(case: Case, base_line: str | None = None):
    """``world validate`` on case.world: a valid summary (exit 0) or a clean error naming the file."""
    argv = ["world", "validate", str(case.world)]
    rc, out, err = call(argv)
    if rc == 0:
        assert err == "" and out.startswith(f"{case.world}: valid (") and out.count("\n") == 1, (out, err)
        if base_line is not None:
            assert out.split(": ", 1)[1] == base_line
        event("valid")
        return None
    line = assert_clean_error(rc, out, err, names=(str(case.world),), argv=argv)
    event(_category(line[len(PREFIX) + len(str(case.world)) + 2:]))
    return line


def _category(what: str) -> str:
    """A coarse class of an error line (key path without indices, or the start of the message),
    for ``--hypothesis-show-statistics``: the fuzz should reach every part of the loader."""
    head = what.split(": ", 1)[0]
    return re.sub(r"\[\d+\]|\d+", "", head)[:40]


BASE_NAMES = ["small", "small", "default", "gen3", "gen7", "png"]


# ------------------------------------------------------------------------------------------ world files


@settings(max_examples=500, **FUZZ)
@given(data=st.data())
def test_mutated_worlds_validate_cleanly(data, bases, base_lines):
    name = data.draw(st.sampled_from(BASE_NAMES), label="base")
    folder, doc, _m = bases[name]
    mutated = data.draw(mutated_doc(doc), label="world")
    with Case(folder) as case:
        case.world.write_text(dump(mutated))
        if mutated == doc:
            check_validate(case, base_lines[name])
        else:
            check_validate(case)


@settings(max_examples=300, **FUZZ)
@given(data=st.data())
def test_corrupted_world_text_validates_cleanly(data, bases):
    name = data.draw(st.sampled_from(BASE_NAMES), label="base")
    folder, doc, _m = bases[name]
    raw = data.draw(corrupted_text((folder / "world.yaml").read_text()), label="bytes")
    with Case(folder) as case:
        case.world.write_bytes(raw)
        check_validate(case)


@settings(max_examples=200, **FUZZ)
@given(doc=random_yaml | world_like())
def test_random_yaml_documents_validate_cleanly(doc, bases):
    folder = bases["small"][0]
    with Case(folder) as case:
        case.world.write_text(dump(doc))
        check_validate(case)


PGM_OPS = ["truncate", "header", "magic", "bytes", "empty", "text"]


@st.composite
def broken_map(draw, mdoc, pgm: bytes):
    """(map YAML text, image bytes: PGM or PNG) with one of them broken."""
    if draw(st.booleans()):
        return dump(draw(mutated_doc(mdoc))), pgm
    if pgm.startswith(b"\x89PNG"):  # flipped bytes anywhere (CRC, IHDR, IDAT), or cut short
        b = bytearray(pgm)
        for _ in range(draw(st.integers(1, 4))):
            at = draw(st.integers(8, 40) | st.integers(8, len(b) - 1))  # often in the header (IHDR)
            b[at] ^= draw(st.integers(1, 255))
        return dump(mdoc), bytes(b) if draw(st.booleans()) else pgm[:draw(st.integers(0, len(pgm) - 1))]
    op = draw(st.sampled_from(PGM_OPS))
    if op == "truncate":
        return dump(mdoc), pgm[:draw(st.integers(0, len(pgm) - 1))]
    if op == "header":
        header = draw(st.sampled_from(["P5\n{w} {h}\n255\n", "P5\n{w} {h}\n0\n", "P5\n{w}\n", "P5 {w} {h} 65536 ",
                                       "P5\n# c\n{w} {h}\n65535\n", "P2\n{w} {h}\n255\n", "P5\n{h} {w}\n255\n",
                                       "P5\n-{w} {h}\n255\n", "P5\n{w}.5 {h}\n255\n", "P5\n99999999 99999999\n255\n",
                                       "P5\n{w} {h}\n1\n", "P5\n1 1\n255\n", "P5\n0 0\n255\n"]))
        lines = pgm.split(b"\n", 3)
        w, h = lines[1].split()
        return dump(mdoc), header.format(w=int(w), h=int(h)).encode() + lines[3]
    if op == "magic":
        return dump(mdoc), draw(st.sampled_from([b"P6", b"P1", b"P3", b"PX", b"\x89P", b"p5"])) + pgm[2:]
    if op == "bytes":
        pos = draw(st.integers(0, 40))
        return dump(mdoc), pgm[:pos] + draw(st.binary(min_size=1, max_size=6)) + pgm[pos:]
    if op == "empty":
        return dump(mdoc), b""
    return dump(mdoc), draw(st.sampled_from([b"P2\n2 2\n255\n1 2 3 x\n", b"P2\n2 2\n255\n1 2\n", b"\x89PNG\r\n\x1a\n",
                                             b"GIF89a", b"not an image"]))


@settings(max_examples=150, **FUZZ)
@given(data=st.data())
def test_broken_map_files_validate_cleanly(data, bases):
    name = data.draw(st.sampled_from(["default", "gen3", "png"]), label="base")
    folder, doc, mdoc = bases[name]
    pgm = (folder / mdoc["image"]).read_bytes()
    text, image = data.draw(broken_map(mdoc, pgm), label="map")
    with Case(folder) as case:
        (case.dir / doc["map"]).write_text(text)
        (case.dir / mdoc["image"]).write_bytes(image)
        assert case.world.is_file()
        check_validate(case)


@settings(max_examples=100, **FUZZ)
@given(data=st.data())
def test_mutated_worlds_check_cleanly(data, bases):
    name = data.draw(st.sampled_from(BASE_NAMES), label="base")
    folder, doc, _m = bases[name]
    mutated = data.draw(mutated_doc(doc), label="world")
    with Case(folder) as case:
        case.world.write_text(dump(mutated))
        argv = ["world", "check", str(case.world)] + (["--json"] if data.draw(st.booleans()) else [])
        rc, out, err = call(argv)
        if rc in (0, 1):  # a valid world: solvable or not, said on stdout
            assert err == "" and out.strip(), (argv, rc, out, err)
        else:
            assert_clean_error(rc, out, err, names=(str(case.world),), argv=argv)


@settings(max_examples=40, **FUZZ)
@given(data=st.data())
def test_mutated_worlds_render_cleanly_and_write_nothing_on_error(data, bases):
    folder, doc, _m = bases["small"]
    mutated = data.draw(mutated_doc(doc), label="world")
    if isinstance(mutated, dict) and data.draw(st.booleans()):  # free text the picture shows
        mutated["name"] = data.draw(st.sampled_from(["$x^{$", "$$", "a$b$c", "\\frac", "%s %d", "{}", "é 名前"])
                                    | st.text(max_size=12), label="name")
    with Case(folder) as case:
        case.world.write_text(dump(mutated))
        target = case.dir / data.draw(st.sampled_from(["top.png", "top.svg", "top.PDF", "t$x$.png", "top.txt",
                                                       "no/such/dir/top.png"]))
        argv = ["world", "render", str(case.world), "-o", str(target)]
        rc, out, err = call(argv)
        if rc == 0:
            assert err == "" and target.is_file() and target.stat().st_size > 0
        else:
            assert_clean_error(rc, out, err, names=(str(case.world), str(target)), argv=argv)
            assert not target.exists(), "an output picture was left behind after an error"


@settings(max_examples=80, **FUZZ)
@given(data=st.data())
def test_valid_rewritings_of_valid_worlds_stay_valid(data, bases, base_lines):
    """Valid inputs answered correctly: the same world written differently (key order, flow or block
    style, explicit defaults, ints as floats, comments) validates with the same summary."""
    name = data.draw(st.sampled_from(BASE_NAMES), label="base")
    folder, doc, _m = bases[name]
    doc = copy.deepcopy(doc)
    if data.draw(st.booleans()):
        doc = dict(data.draw(st.permutations(list(doc.items()))))
    for p in doc["people"]:
        if data.draw(st.booleans()):
            p.setdefault("height", 0.35)
        if data.draw(st.booleans()) and p.get("role", "woman") == "woman":
            p["role"] = "woman"
    for r in doc.get("rings") or []:
        if data.draw(st.booleans()):
            r.setdefault("height", 0.4)
    for c in doc.get("cylinders") or []:
        if data.draw(st.booleans()):
            c.setdefault("radius", 0.12)
    if data.draw(st.booleans()):
        doc.setdefault("wall_height", 0.5)
    if data.draw(st.booleans()) and isinstance(doc.get("time_budget", 900), int):
        doc["time_budget"] = float(doc.get("time_budget", 900))
    if data.draw(st.booleans()):
        doc["name"] = data.draw(st.text(min_size=0, max_size=20))
    style = data.draw(st.sampled_from([None, True, False]))
    text = dump(doc, sort_keys=data.draw(st.booleans()), default_flow_style=style)
    if data.draw(st.booleans()):
        text = "# a comment\n" + text.replace("\n", "  # trailing\n", 1) if not text.startswith("{") else text
    with Case(folder) as case:
        case.world.write_text(text)
        check_validate(case, base_lines[name])


# ------------------------------------------------------------------------------------------ regressions
# (each bug the fuzz found in reading world files, as a plain test)


@pytest.mark.parametrize("name", ["a\x00b.yaml", "\ud800.yaml"])
def test_world_path_with_nul_or_lone_surrogate(name, capsys):
    line = one_error(["world", "validate", name], capsys)
    assert "cannot read world file" in line and "\x00" not in line


@pytest.mark.parametrize("text, phrase", [
    ("[" * 5000 + "]" * 5000, "nested too deeply"),
    ("a:\n" + "".join("  " * i + "b:\n" for i in range(1, 2000)), "nested too deeply"),
    ("format: 1\nname: " + "7" * 5000 + "\n", "not valid YAML"),
    ("format: 1\x00\n", "unacceptable character #x0000 at position 9"),
])
def test_yaml_too_deep_too_long_or_with_nul(text, phrase, tmp_path, capsys):
    path = tmp_path / "world.yaml"
    path.write_text(text)
    line = one_error(["world", "validate", str(path)], capsys)
    assert f"{path}: not valid YAML" in line and phrase in line


def test_key_with_newline_and_huge_value_make_one_short_line(world_doc, write_world, capsys):
    world_doc["a\nb"] = 1
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "'a\\nb': unknown key" in line
    del world_doc["a\nb"]
    world_doc["people"][1]["name"] = ["x"] * 10000
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "people[1].name: expected a string, got a list ['x', 'x'" in line and len(line) < 300


def test_name_with_trailing_newline_is_refused(world_doc, write_world, capsys):
    world_doc["people"][1]["name"] = "anna\n"
    world_doc["people"][0]["approves"] = ["anna\n"]
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "people[1].name: expected a name of a-z" in line and "'anna\\n'" in line


@pytest.mark.parametrize("image", ["nonface:²", "nonface:" + "1" * 5000])
def test_poster_nonface_index_not_ascii_digits(image, world_doc, write_world, capsys):
    world_doc["posters"][0]["image"] = image
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "posters[0].image: expected nonface:<0..99>" in line and len(line) < 300


def test_poster_path_too_long(world_doc, write_world, capsys):
    world_doc["posters"][0]["image"] = "a" * 5000 + ".png"
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "posters[0].image: cannot read poster image" in line and "File name too long" in line


def test_map_and_map_image_paths_with_nul(world_doc, write_world, tmp_path, capsys):
    del world_doc["grid"]
    world_doc["map"] = "a\x00b.yaml"
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "map: " in line and "cannot read map file" in line
    (tmp_path / "room.map.yaml").write_text('image: "a\\0b.pgm"\nresolution: 0.05\norigin: [0, 0, 0]\n')
    world_doc["map"] = "room.map.yaml"
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "room.map.yaml: image: " in line and "cannot read map image" in line
    (tmp_path / "room.map.yaml").write_text("[" * 1500)
    line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "room.map.yaml: not valid YAML" in line


@pytest.mark.parametrize("key, value", [("people.1.at", {"x": 1e300, "y": 1e300}),
                                        ("robot.start", {"x": -1e20, "y": 0.0}),
                                        ("cylinders.0.at", {"x": 0.5, "y": 1e19})])
def test_far_points_are_outside_the_map_without_numpy_warnings(key, value, world_doc, write_world, capsys):
    *head, last = key.split(".")
    node = world_doc
    for k in head:
        node = node[int(k)] if k.isdigit() else node[k]
    node[last] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's cast RuntimeWarning was a second stderr line
        line = one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "expected a point in free space" in line and "outside the map" in line


@pytest.mark.parametrize("name", ["$x^{$", "$$", "a$\\frac$b"])
def test_render_free_text_is_not_mathtext(name, world_doc, write_world, tmp_path, capsys):
    world_doc["name"] = name
    out = tmp_path / "t$op$.png"
    assert main(["world", "render", str(write_world(world_doc, "w$x$.yaml")), "-o", str(out)]) == 0
    assert capsys.readouterr().err == "" and out.stat().st_size > 0


def test_corrupt_png_map_is_one_line_even_on_file_descriptor_2(world_doc, write_world, tmp_path, capfd):
    """libpng wrote 'libpng error: IHDR: CRC error' straight to descriptor 2: a second line."""
    import cv2

    png = bytearray(cv2.imencode(".png", np.full((60, 80), 254, np.uint8))[1].tobytes())
    png[16] ^= 0xFF  # inside IHDR: a CRC error
    (tmp_path / "room.png").write_bytes(bytes(png))
    (tmp_path / "room.map.yaml").write_text("image: room.png\nresolution: 0.05\norigin: [-2.0, -1.5, 0.0]\n")
    del world_doc["grid"]
    world_doc["map"] = "room.map.yaml"
    assert main(["world", "validate", str(write_world(world_doc))]) == 2
    out, err = capfd.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(PREFIX) and "not a readable PGM or PNG image" in err


def test_devices_and_fifos_are_refused_not_read_forever(tmp_path):
    """/dev/zero was read until memory ran out, a FIFO waited forever: in a child process with a
    memory cap and a timeout, so that a regression fails instead of taking the machine down."""
    import resource
    import subprocess
    import sys

    os.mkfifo(tmp_path / "fifo.yaml")
    world = yaml.safe_load((default_world_path()).read_text())
    (tmp_path / "m.yaml").write_text("image: /dev/zero\nresolution: 0.05\norigin: [0, 0, 0]\n")
    world["map"] = str(tmp_path / "m.yaml")
    (tmp_path / "w.yaml").write_text(yaml.safe_dump(world))
    code = ("import sys\nfrom mission.cli import main\n"
            f"for argv in {[['world', 'validate', '/dev/zero'], ['world', 'validate', str(tmp_path / 'fifo.yaml')], ['plan', '--map', '/dev/zero', '--start', '0,0,0', '--goal', '1,0,0'], ['world', 'validate', str(tmp_path / 'w.yaml')]]!r}:\n"
            "    assert main(argv) == 2\n")

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, preexec_fn=cap)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stderr.splitlines()
    assert len(lines) == 4 and all(ln.startswith(PREFIX) for ln in lines), lines
    assert lines[0].endswith("/dev/zero: expected a world file, got a device or a pipe")
    assert lines[1].endswith("fifo.yaml: expected a world file, got a device or a pipe")
    assert lines[2].endswith("/dev/zero: expected a map_server YAML file, got a device or a pipe")
    assert lines[3].endswith("image: /dev/zero: expected a map image file, got a device or a pipe")
