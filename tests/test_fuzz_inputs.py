"""Bad input, fuzzed: malformed world files and argument lists are always answered cleanly.

The rule (README, "Command line"): bad input prints exactly one line on stderr,
``mission: error: <file or argument>: <key path>: <what was expected>``, exits with status 2, with
no traceback and nothing half-written. Hypothesis generates

* world files: the bundled default world, the small inline-grid room of conftest and generated
  worlds, mutated (keys deleted, types changed, NaN/inf, huge, negative and tiny numbers, wrong
  colours and names, duplicated entries, unknown keys, lists where mappings belong, deep junk),
  their text corrupted (truncated, spliced bytes, broken YAML syntax, non-UTF-8, empty), their
  map files broken (map YAML fields, PGM header and pixels), and fully random YAML documents;
  checked through ``mission world validate``, ``world check`` and ``world render`` in process;
* argument lists for every subcommand, each with exactly one bad fragment (unknown option,
  missing value, non-number, out-of-range number, bad range or pose or command list, bad choice,
  missing or wrong kind of path, missing required option, stray token).

Valid inputs hypothesis happens to produce must be answered correctly: ``world validate`` of a
valid world exits 0 with its summary line. No generated argument list may start real work: every
argv is invalid by construction and the heavy entry points (the simulator, missions, evals,
benches, planners, the world generator, rendering) are replaced by a guard that fails the test
loudly if one is reached.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import io
import math
import os
import re
import shutil
import tempfile
import traceback
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from mission.cli import build_parser, main
from sim.assets import default_world_path
from sim.generator import generate_world as _real_generate_world  # before any guard replaces it

from conftest import SMALL_WORLD, room_rows

#: conftest's small room at 0.1 m (the same walls, a quarter of the cells: faster to parse)
SMALL_DOC = copy.deepcopy(SMALL_WORLD)
SMALL_DOC["grid"] = {"resolution": 0.1, "origin": [-2.0, -1.5, 0.0], "rows": room_rows(40, 30, 1)}

FUZZ = dict(deadline=None, derandomize=True, database=None, print_blob=False,
            suppress_health_check=list(HealthCheck))
PREFIX = "mission: error: "
#: warnings Python shows by default (they would be extra stderr lines for a user)
SHOWN = (UserWarning, RuntimeWarning, FutureWarning, SyntaxWarning, BytesWarning, ResourceWarning)


# ------------------------------------------------------------------------------------------ harness


class HeavyWorkStarted(BaseException):
    """A generated argument list reached real work (a mission, a bench, ...): a bug in the test or
    an input check that comes too late. BaseException: nothing in the code under test catches it."""


def call(argv: list[str], *, allow_heavy: bool = False) -> tuple[object, str, str]:
    """Run ``mission.cli.main(argv)`` in process: (exit status, stdout, stderr). A crash becomes
    status 'crash' with its traceback in stderr; shown warnings are appended to stderr. With
    ``allow_heavy`` a valid argv stopped by the guard gives status 'heavy' instead of failing."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, tempfile.TemporaryFile() as fd2:
        warnings.simplefilter("always")
        saved = os.dup(2)  # what C libraries (libpng, ...) write to file descriptor 2 counts too
        os.dup2(fd2.fileno(), 2)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    rc = main(argv)
                except SystemExit as exc:
                    rc = exc.code
                except HeavyWorkStarted:
                    if not allow_heavy:
                        raise
                    rc = "heavy"
                except Exception:  # noqa: BLE001 - a crash is what we look for
                    rc = "crash"
                    err.write(traceback.format_exc())
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        fd2.seek(0)
        text = fd2.read().decode(errors="backslashreplace") + err.getvalue()
    for w in caught:
        if issubclass(w.category, SHOWN):
            text += f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n"
    return rc, out.getvalue(), text


def assert_clean_error(rc, out: str, err: str, *, names=(), argv=None) -> str:
    """Exit 2, one stderr line ``mission: error: ...`` naming one of ``names``, nothing else."""
    ctx = f"argv={argv!r}\nstatus={rc!r}\nstdout={out[-2000:]!r}\nstderr={err[-4000:]}"
    assert "Traceback" not in err, ctx
    assert rc == 2, ctx
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), ctx
    line = lines[0]
    assert line.startswith(PREFIX), ctx
    assert len(line) > len(PREFIX) + 8, ctx  # says something
    assert len(line) <= 800, ctx  # one readable line, not a dump
    if names:
        assert any(n in line for n in names), f"the line names none of {names!r}\n{ctx}"
    assert out == "", ctx
    return line


@pytest.fixture(scope="module", autouse=True)
def one_parser():
    """main() builds its parser on every call (argparse's gettext look-ups: ~10 ms); the fuzz calls
    it thousands of times, so it gets one parser, built once (argparse parsers are reusable)."""
    import mission.cli

    parser = mission.cli.build_parser()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mission.cli, "build_parser", lambda: parser)
        yield


@pytest.fixture(scope="module")
def fuzz_dir():
    """A scratch directory, the working directory during the fuzz (relative junk paths land here)."""
    d = Path(tempfile.mkdtemp(prefix="mission-fuzz-"))
    (d / "dir.png").mkdir()  # a directory where a picture is expected
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def guard():
    """Replace every heavy entry point by a loud failure (for the whole test function: all of its
    hypothesis examples)."""

    def stop(name):
        def heavy(*a, **k):
            raise HeavyWorkStarted(f"a generated argument list started real work: {name}")
        return heavy

    import mission.bench.exploration
    import mission.bench.lattice_goals
    import mission.bench.localization
    import mission.bench.perception
    import mission.bench.planners
    import mission.commands.eval
    import mission.fault_matrix
    import mission.commands.perceive
    import mission.render
    import mission.run
    import navigation.lattice
    import navigation.planner2d
    import sim.drive
    import sim.generator
    import sim.simulator

    targets = [(mission.run, "run_mission"), (mission.commands.eval, "_one"), (mission.commands.eval, "ProcessPoolExecutor"),
               (mission.fault_matrix, "run_matrix"),
               (sim.drive, "drive"), (mission.commands.perceive, "perceive"), (sim.generator, "generate_world"),
               (mission.render, "render_world"), (sim.simulator.Simulation, "__init__"),
               (navigation.lattice.LatticePlanner, "plan"), (navigation.planner2d.GridPlanner, "plan")]
    targets += [(mission.bench.planners, "bench_task"),
                (mission.bench.localization, "loc_timing"), (mission.bench.localization, "loc_spins"),
                (mission.bench.localization, "loc_drive"), (mission.bench.exploration, "exploration_world"),
                (mission.bench.lattice_goals, "lattice_goal_tasks"), (mission.bench.lattice_goals, "run_lattice_goal"),
                (mission.bench.perception, "perception_frames"),
                (mission.bench.perception, "bench_perception_resolution")]
    with pytest.MonkeyPatch.context() as mp:
        for obj, name in targets:
            mp.setattr(obj, name, stop(f"{getattr(obj, '__name__', obj)}.{name}"))
        yield


# ------------------------------------------------------------------------------------------ base worlds


@pytest.fixture(scope="module")
def bases(fuzz_dir):
    """name -> (directory with the world's files, world document, map document or None)."""
    root = fuzz_dir / "_bases"
    out = {}
    d = root / "default"
    shutil.copytree(default_world_path().parent, d)
    out["default"] = d
    for seed in (3, 7):
        out[f"gen{seed}"] = _real_generate_world(seed, root / f"gen{seed}").parent
    small = root / "small"
    small.mkdir(parents=True)
    (small / "world.yaml").write_text(yaml.safe_dump(SMALL_DOC, sort_keys=False))
    out["small"] = small
    png = root / "png"  # generated world 3 with its map image as an 8-bit PNG
    shutil.copytree(out["gen3"], png)
    import cv2

    cv2.imwrite(str(png / "map.png"), cv2.imread(str(png / "map.pgm"), cv2.IMREAD_UNCHANGED))
    (png / "map.pgm").unlink()
    (png / "map.yaml").write_text((png / "map.yaml").read_text().replace("map.pgm", "map.png"))
    out["png"] = png
    docs = {}
    for name, folder in out.items():
        doc = yaml.safe_load((folder / "world.yaml").read_text())
        mdoc = yaml.safe_load((folder / doc["map"]).read_text()) if "map" in doc else None
        docs[name] = (folder, doc, mdoc)
    return _Quiet(docs)


@pytest.fixture(scope="module")
def base_lines(bases):
    """The ``world validate`` line of every unmutated base world (they must be valid)."""
    lines = {}
    for name, (folder, _doc, _m) in bases.items():
        rc, out, err = call(["world", "validate", str(folder / "world.yaml")])
        assert rc == 0 and err == "", (name, err)
        lines[name] = out.split(": ", 1)[1]
    return _Quiet(lines)


class _Quiet(dict):
    """A fixture value hypothesis does not print in full when an example fails."""

    def __repr__(self):
        return f"<{len(self)} entries>"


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


# ------------------------------------------------------------------------------------------ argument lists

# option -> kind of value (None: a flag); "required" lists the options a command needs
SPECS = {
    ("run",): dict(opts={"--world": "world", "--seed": "seed", "--noise": ("none", "default", "harsh"),
                         "--gui": None, "--report": "outdir", "--quiet": None, "--json": None}),
    ("eval",): dict(opts={"--seeds": "seeds", "--jobs": "jobs", "--noise": ("none", "default", "harsh"),
                          "-o": "outfile_json", "--keep-worlds": "outdir", "--matrix": None, "--cells": "cells"},
                    required=["--seeds"]),
    ("tree",): dict(opts={"--format": ("dot", "svg", "png", "ascii"), "-o": "outfile_tree"}),
    ("world", "validate"): dict(pos=["world"]),
    ("world", "render"): dict(pos=["world"], opts={"-o": "outfile_png"}, required=["-o"]),
    ("world", "generate"): dict(opts={"--seed": "seed", "-o": "outdir"}, required=["--seed", "-o"]),
    ("world", "check"): dict(pos=["world"], opts={"--json": None}),
    ("drive",): dict(opts={"--world": "world", "--commands": "commands", "--frames": "outdir", "--seed": "seed",
                           "--noise": ("none", "default", "harsh"), "--gui": None, "--json": None},
                     required=["--commands"]),
    ("plan",): dict(opts={"--map": "map", "--start": "pose", "--goal": "pose", "--planner": ("grid", "lattice"),
                          "--headings": ("8", "16"), "--json": None}, required=["--map", "--start", "--goal"]),
    ("perceive",): dict(opts={"--world": "world", "--seed": "seed", "--noise": ("none", "default"), "--json": None}),
    ("bench", "planners"): dict(opts={"--runs": "runs", "--maps": "indir", "--baseline-budget": "seconds",
                                      "--nx-max-bins": "count", "--json": None}),
    ("bench", "localization"): dict(opts={"--updates": "updates", "--worlds": "count", "--distance": "metres",
                                          "--json": None}),
    ("bench", "exploration"): dict(opts={"--worlds": "worlds", "--json": None}),
    ("bench", "lattice-goals"): dict(opts={"--trials": "trials", "--seed": "seed", "--world": "world",
                                           "--json": None}),
    ("bench", "perception"): dict(opts={"--min-frames": "frames", "--baseline-frames": "trials",
                                        "--iterations": "trials", "--seed": "seed", "--json": None}),
}

GOOD = {  # valid values of each kind (relative to the fuzz directory)
    "world": ["default", "_bases/small/world.yaml"], "seed": ["0", "7", "123"], "outdir": ["out-dir", "new/sub"],
    "seeds": ["1-3", "4", "1,2,5"], "jobs": ["1", "2"], "outfile_json": ["eval.json"],
    "outfile_tree": ["tree.dot", "tree.txt"], "outfile_png": ["top.png", "top.svg"],
    "commands": ["0.2,0,1", "0.1,0.5,2;0,0,0.5"], "map": ["_bases/default/map.yaml"],
    "pose": ["0,0,0", "0.1,-0.6,1.5", "-1,0.5,0"], "indir": ["_bases"], "runs": ["5", "9"],
    "seconds": ["1", "30.5"], "count": ["0", "3", "1000"], "updates": ["50", "80"], "metres": ["1", "5.5"],
    "worlds": ["1", "4"], "trials": ["1", "3"], "frames": ["50", "60"],
}
INT_KINDS = {"seed", "jobs", "runs", "count", "updates", "worlds", "trials", "frames"}
FLOAT_KINDS = {"seconds", "metres"}
BAD = {  # semantically bad values of each kind: each must be refused before any work starts
    "seed": ["-1", "-100", "-9999999999999999999999"],
    "jobs": ["0", "-3"], "runs": ["4", "0", "-5"], "updates": ["49", "0", "-1"], "worlds": ["0", "-2"],
    "trials": ["0", "-1"], "frames": ["49", "0", "-7"], "count": ["-1", "-50"],
    "seconds": ["-1", "0", "nan", "inf", "-inf"], "metres": ["-1", "nan", "inf", "-0.5"],
    "seeds": ["5-3", "-3", "a-b", "1-", "-", "1--3", "1-2-3", "x", ",x", "1,,a", "3,-1", "1.5", "0-99999999999",
              "1-3,5", " - ", "٣-١"],
    "commands": ["", ";", "1,2", "a,b,c", "0.1,0,-1", "0.1,0,2;x", "nan,0,1", "0,nan,1", "inf,0,1", "0,0,nan",
                 "0,0,inf", "0,0,1e7", "1,2,3,4", "0.1 0 1", "0.1;0;1", ",,"],
    "pose": ["", "1,2", "1,2,3,4", "a,b,c", "nan,0,0", "0,inf,0", "0,0,-inf", "1;2;3", "1 2 3", ",,", "1e999,0,0",
             "0,0,nan"],
    "world": ["nope.yaml", "no/such/dir/world.yaml", ".", "_bases", "_bases/default/map.pgm",
              "_bases/default/map.yaml", "/dev/null", "a" * 300, "\x00", "a\x00b.yaml", "\ud800.yaml"],
    "map": ["nope.yaml", ".", "_bases/default/map.pgm", "_bases/default/world.yaml", "/dev/null", "a" * 300,
            "a\x00b.yaml"],
    "outdir": ["_bases/small/world.yaml", "_bases/small/world.yaml/sub", "/dev/null"],
    "outfile_json": ["_bases", "no/such/dir/eval.json", "_bases/small/world.yaml/eval.json"],
    "outfile_tree": [".", "_bases", "no/such/dir/tree.dot", "_bases/small/world.yaml/tree.dot"],
    "outfile_png": ["top.txt", "top", "no/such/dir/top.png", "_bases/small/world.yaml/top.png", "dir.png",
                    ".png"],
    "indir": ["nope-dir", "_bases/small/world.yaml", "a\x00b"],
    "cells": ["", "nosuch", ",,", "a b", "nominal,", "NOMINAL"],  # bad alone, and without --matrix
}
CHOICE_BAD = ["", "loud", "NONE", "Default", "ascii ", "jpg", "4", "32", "lattice2", "\n", "-", "é"]


@functools.lru_cache(maxsize=None)
def _parser_for(cmd):
    p = build_parser()
    for name in cmd:
        sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
        p = sub.choices[name]
    return p


@functools.lru_cache(maxsize=None)
def _option_strings(cmd) -> list[str]:
    return [s for a in _parser_for(cmd)._actions for s in a.option_strings]


def _faults_option(cmd) -> str | None:
    """The ``--faults`` option where it exists (it is being added to run and eval)."""
    return "--faults" if "--faults" in _option_strings(cmd) else None


def _not_int(s: str) -> bool:
    try:
        int(s)
    except ValueError:
        return True
    return False


def _not_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return True
    return False


def _is_option_like(tok: str, cmd) -> bool:
    """Would argparse take ``tok`` for one of the command's options (or an abbreviation of one)?"""
    if not tok.startswith("-"):
        return False
    return any(o.startswith(tok.split("=", 1)[0]) for o in _option_strings(cmd) + ["-h", "--help", "--version"]) \
        or tok.split("=", 1)[0] in ("-", "--")


def _escaped(s: str) -> str:
    """How a one-line error shows ``s`` (control characters escaped)."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in s)


@st.composite
def bad_argv(draw):
    """(argv, names the error line must contain one of, paths that must not exist afterwards)."""
    cmd = draw(st.sampled_from(sorted(SPECS)))
    spec = SPECS[cmd]
    opts = dict(spec.get("opts", {}))
    faults = _faults_option(cmd)
    if faults:
        opts[faults] = "faults"
    required = list(spec.get("required", []))
    positional = list(spec.get("pos", []))
    kinds = ["unknown", "missing_value", "choice", "stray", "missing_required", "missing_positional",
             "not_number", "bad_value", "bad_value", "bad_value", "equals_junk"]
    kind = draw(st.sampled_from(kinds))
    typed = [o for o, k in opts.items() if k in INT_KINDS | FLOAT_KINDS]
    valued = [o for o, k in opts.items() if k is not None and not isinstance(k, tuple)]
    badable = [o for o, k in opts.items() if k in BAD or k == "faults"] + (["<pos>"] if positional else [])
    choices = [o for o, k in opts.items() if isinstance(k, tuple)]
    if kind == "missing_required" and not required:
        kind = "unknown"
    if kind == "missing_positional" and not positional:
        kind = "unknown"
    if kind == "not_number" and not typed:
        kind = "bad_value"
    if kind == "choice" and not choices:
        kind = "bad_value"
    if kind in ("missing_value", "equals_junk") and not valued:
        kind = "unknown"

    bad_tokens: list[str] = []
    names: list[str] = []
    skip: set[str] = set()  # options the good part must not give (it would override the bad value)
    pos_values = [draw(st.sampled_from(GOOD[k])) for k in positional]
    last: list[str] = []
    fresh: list[str] = []  # output paths that must not exist after the error

    if kind == "unknown":
        tok = "--" + draw(st.text("abcdefghijklmnopqrstuvwxyz-", min_size=1, max_size=10))
        tok = draw(st.sampled_from([tok, "-Q", "-x", "-1x", "--=", "--json=yes" if "--json" in opts else "-Z"]))
        if _is_option_like(tok, cmd) and tok != "--json=yes":
            tok = "--zz-not-an-option"
        bad_tokens = [tok]
        names = [tok, _escaped(tok), "--json"]
    elif kind == "equals_junk":
        opt = draw(st.sampled_from(valued))
        if True:
            kind_ = opts[opt]
            val = draw(st.sampled_from(BAD.get(kind_, ["nosuch-fault:9"]) if kind_ != "faults" else FAULTS_BAD))
            bad_tokens = [f"{opt}={val}"]
            names = [opt, val, _escaped(val)]
        skip.add(opt)
        names = names or [opt]
    elif kind == "missing_value":
        opt = draw(st.sampled_from(valued))
        last = [opt]
        skip.add(opt)
        names = [opt]
    elif kind == "choice":
        opt = draw(st.sampled_from(choices))
        val = draw(st.sampled_from(CHOICE_BAD) | st.text(max_size=6))
        if val in opts[opt] or val.startswith("-"):
            val = "not-a-choice"
        bad_tokens = [opt, val]
        skip.add(opt)
        names = [opt]
    elif kind == "stray":
        tok = draw(st.sampled_from(["extra", "world", "run", "1", "default", "é", "a b", "tree"])
                   | st.text(min_size=1, max_size=8))
        if tok.startswith("-") or not tok.strip() or tok in ("default",) or tok in SPECS_FIRST:
            tok = "stray-token"
        bad_tokens = [tok]
        names = [tok, _escaped(tok), "unrecognized", "required"]
    elif kind == "missing_required":
        opt = draw(st.sampled_from(required))
        skip.add(opt)
        names = [opt, "required"]
    elif kind == "missing_positional":
        pos_values = []
        names = ["required"]
    elif kind == "not_number":
        opt = draw(st.sampled_from(typed))
        base = st.sampled_from(["x", "1.5", "1e3", "", " ", "0x10", "1,2", "one", "½", "--", "١٢.x", "1_000_"])
        val = draw(base | st.text(max_size=6))
        if opts[opt] in INT_KINDS and not _not_int(val):
            val = "x"
        if opts[opt] in FLOAT_KINDS and not _not_float(val):
            val = "x"
        bad_tokens = [f"{opt}={val}"] if val.startswith("-") else [opt, val]
        skip.add(opt)
        names = [opt]
    else:  # bad_value
        opt = draw(st.sampled_from(badable))
        if opt == "<pos>":
            val = draw(st.sampled_from(BAD["world"]))
            pos_values = [val]
            names = [val, _escaped(val), "file"]
        else:
            kind_ = opts[opt]
            val = draw(st.sampled_from(FAULTS_BAD if kind_ == "faults" else BAD[kind_]))
            bad_tokens = [f"{opt}={val}"] if val.startswith("-") else [opt, val]
            skip.add(opt)
            names = [opt, val, _escaped(val)]
            if kind_ in ("outdir", "outfile_json", "outfile_tree", "outfile_png") and not Path(val).exists():
                fresh.append(val)

    # the good part: required options first (unless skipped), then some optional ones; each option
    # with its value is one group, the groups are shuffled with the bad one among them
    groups: list[list[str]] = []
    for o in required:
        if o not in skip:
            groups.append([o, draw(st.sampled_from(GOOD[opts[o]]))])
    for o in (draw(st.lists(st.sampled_from(sorted(opts)), unique=True, max_size=3)) if opts else []):
        k = opts[o]
        if o in skip or o in required or (k is not None and not isinstance(k, tuple) and k not in GOOD):
            continue  # faults and cells: only ever the bad fragment
        if k is None:
            if o == "--gui":
                continue  # --gui without a display is refused: that would be a second error
            groups.append([o])
        else:
            value = draw(st.sampled_from(k)) if isinstance(k, tuple) else draw(st.sampled_from(GOOD[k]))
            groups.append([o, value])
            if k in ("outdir", "outfile_json", "outfile_tree", "outfile_png"):
                fresh.append(value)
    if bad_tokens:
        groups.insert(draw(st.integers(0, len(groups))), bad_tokens)
    groups = draw(st.permutations(groups))
    argv = list(cmd) + pos_values + [t for g in groups for t in g] + last
    return argv, [n for n in names if n], fresh


SPECS_FIRST = {c[0] for c in SPECS} | {c[-1] for c in SPECS}
FAULTS_BAD = ["", "nosuch", "nosuch-fault:0.5", "slip=-1", "::", "nan", "@@", "camera:2:x", "=", ",", "a b", "NONE",
              "odom_slip=-1", "odom_slip=nan", "odom_slip=2", "odom_slip=1e400", "odom_slip=0.5@-3",
              "odom_slip=0.5@1+-2", "odom_slip=0.5@1+0", "kidnap=x", "odom_slip=", "odom_slip=0.5@",
              "odom_slip=0.5,odom_slip=0.5", "mild,", "Odom_slip=0.5"]


@settings(max_examples=900, **FUZZ)
@given(case=bad_argv())
def test_bad_argument_lists_are_refused_cleanly(case, fuzz_dir, bases, guard):
    argv, names, fresh = case
    rc, out, err = call(argv)
    assert_clean_error(rc, out, err, names=names, argv=argv)
    for p in fresh:
        assert not Path(p).exists(), f"{p} was created although the command was refused"


@settings(max_examples=150, **FUZZ)
@given(argv=st.lists(st.sampled_from(["run", "eval", "tree", "world", "validate", "render", "generate", "check",
                                      "drive", "plan", "perceive", "bench", "planners", "localization",
                                      "--seed", "-o", "--world", "--json", "x", "1", "-1", "--", "default",
                                      "--bogus", "=", "--seeds", "5-3"]) | st.text(max_size=8), max_size=6))
def test_random_argument_lists_never_crash(argv, fuzz_dir, bases, guard):
    """Any argv at all: a clean error, help (exit 0 or 2, on stdout), or an instant command's answer."""
    if any(t in ("-h", "--help", "--version") or t.startswith("--h") or t.startswith("--v") for t in argv):
        argv = [t for t in argv if not (t in ("-h", "--help", "--version") or t.startswith(("--h", "--v")))]
    rc, out, err = call(argv, allow_heavy=True)
    assert "Traceback" not in err, (argv, err)
    assert rc in (0, 1, 2, "heavy"), (argv, rc, err)
    if err:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(PREFIX), (argv, rc, err)
    if rc == 2 and not err:  # a command group without its subcommand: its help, on stdout
        assert "usage: mission" in out, (argv, out)


# ------------------------------------------------------------------------------------------ regressions
# (each bug the fuzz found, as a plain test)


def _one_error(argv, capsys) -> str:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    assert "Traceback" not in err and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIX), lines
    return lines[0]


@pytest.mark.parametrize("name", ["a\x00b.yaml", "\ud800.yaml"])
def test_world_path_with_nul_or_lone_surrogate(name, capsys):
    line = _one_error(["world", "validate", name], capsys)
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
    line = _one_error(["world", "validate", str(path)], capsys)
    assert f"{path}: not valid YAML" in line and phrase in line


def test_key_with_newline_and_huge_value_make_one_short_line(world_doc, write_world, capsys):
    world_doc["a\nb"] = 1
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "'a\\nb': unknown key" in line
    del world_doc["a\nb"]
    world_doc["people"][1]["name"] = ["x"] * 10000
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "people[1].name: expected a string, got a list ['x', 'x'" in line and len(line) < 300


def test_name_with_trailing_newline_is_refused(world_doc, write_world, capsys):
    world_doc["people"][1]["name"] = "anna\n"
    world_doc["people"][0]["approves"] = ["anna\n"]
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "people[1].name: expected a name of a-z" in line and "'anna\\n'" in line


@pytest.mark.parametrize("image", ["nonface:²", "nonface:" + "1" * 5000])
def test_poster_nonface_index_not_ascii_digits(image, world_doc, write_world, capsys):
    world_doc["posters"][0]["image"] = image
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "posters[0].image: expected nonface:<0..99>" in line and len(line) < 300


def test_poster_path_too_long(world_doc, write_world, capsys):
    world_doc["posters"][0]["image"] = "a" * 5000 + ".png"
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "posters[0].image: cannot read poster image" in line and "File name too long" in line


def test_map_and_map_image_paths_with_nul(world_doc, write_world, tmp_path, capsys):
    del world_doc["grid"]
    world_doc["map"] = "a\x00b.yaml"
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "map: " in line and "cannot read map file" in line
    (tmp_path / "room.map.yaml").write_text('image: "a\\0b.pgm"\nresolution: 0.05\norigin: [0, 0, 0]\n')
    world_doc["map"] = "room.map.yaml"
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "room.map.yaml: image: " in line and "cannot read map image" in line
    (tmp_path / "room.map.yaml").write_text("[" * 1500)
    line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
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
        line = _one_error(["world", "validate", str(write_world(world_doc))], capsys)
    assert "expected a point in free space" in line and "outside the map" in line


def test_output_paths_that_are_directories_or_under_files(tmp_path, capsys):
    (tmp_path / "d.png").mkdir()
    afile = tmp_path / "f.txt"
    afile.write_text("x")
    cases = [
        (["tree", "-o", str(tmp_path)], "expected a file name, got a directory"),
        (["tree", "-o", str(afile / "t.dot")], "is not a directory"),
        (["world", "render", "default", "-o", str(tmp_path / "d.png")], "expected a file name, got a directory"),
        (["world", "render", "default", "-o", str(afile / "t.png")], "is not a directory"),
        (["world", "generate", "--seed", "1", "-o", str(afile / "w")], "is not a directory"),
        (["eval", "--seeds", "1", "-o", str(tmp_path)], "expected a file name, got a directory"),
        (["eval", "--seeds", "1", "--keep-worlds", str(afile)], "exists and is not a directory"),
        (["run", "--report", str(afile / "r")], "is not a directory"),
        (["drive", "--commands", "0,0,1", "--frames", str(afile / "f")], "is not a directory"),
        (["tree", "-o", "a\x00b"], "no NUL character"),
    ]
    for argv, phrase in cases:
        assert phrase in _one_error(argv, capsys), argv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.png", "f.txt"]


@pytest.mark.parametrize("argv, phrase", [
    (["eval", "--seeds", "3,-1"], "--seeds 3,-1: expected seeds >= 0"),
    (["eval", "--seeds", "0-99999999999"], "expected at most 10000 seeds"),
    (["run", "--seed", "-1"], "--seed -1: expected an integer >= 0"),
    (["drive", "--seed", "-1", "--commands", "0,0,1"], "--seed -1: expected an integer >= 0"),
    (["drive", "--commands", "nan,0,1"], "expected finite v and omega"),
    (["drive", "--commands", "0,inf,1"], "expected finite v and omega"),
    (["bench", "lattice-goals", "--seed", "-1"], "--seed -1: expected an integer >= 0"),
    (["bench", "perception", "--seed", "-1"], "--seed -1: expected an integer >= 0"),
    (["bench", "planners", "--baseline-budget", "nan"], "--baseline-budget nan: expected a number of seconds > 0"),
    (["bench", "planners", "--baseline-budget", "-1"], "expected a number of seconds > 0"),
    (["bench", "planners", "--nx-max-bins", "-1"], "--nx-max-bins -1: expected an integer >= 0"),
    (["bench", "planners", "--maps", "/nonexistent/maps"], "--maps /nonexistent/maps: expected a directory of maps"),
    (["bench", "localization", "--distance", "nan"], "--distance nan: expected a number of metres > 0"),
    (["bench", "localization", "--worlds", "-1"], "--worlds -1: expected an integer >= 0"),
    (["bench", "lattice-goals", "--world", "/nonexistent/w.yaml"], "/nonexistent/w.yaml: world file not found"),
    (["plan", "--map", "m.yaml", "--start", "1e300,0,0", "--goal", "0,0,0"], "expected x and y within"),
])
def test_bad_values_refused_before_any_work(argv, phrase, guard, capsys):
    assert phrase in _one_error(argv, capsys)


def test_argparse_errors_are_mission_error_lines_naming_the_command(capsys):
    line = _one_error(["world", "validate"], capsys)
    assert line == "mission: error: world validate: the following arguments are required: file"
    line = _one_error(["world", "validate", "default", "x\ny"], capsys)
    assert line == "mission: error: unrecognized arguments: x\\ny"
    assert "run: argument --seed: invalid int value: 'x'" in _one_error(["run", "--seed", "x"], capsys)


@pytest.mark.parametrize("group, needle", [(["world"], "validate"), (["bench"], "planners"), ([], "COMMAND")])
def test_a_command_group_alone_shows_its_help_and_exits_2(group, needle, capsys):
    assert main(group) == 2
    out, err = capsys.readouterr()
    assert err == "" and out.startswith(f"usage: mission {' '.join(group)}".rstrip()) and needle in out


def test_lattice_goals_world_default_is_the_bundled_world(guard, capsys):
    with pytest.raises(HeavyWorkStarted):  # it got past loading the world
        main(["bench", "lattice-goals", "--world", "default", "--trials", "1"])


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


@pytest.mark.parametrize("argv", [["bench", "exploration", "--worlds=--"], ["run", "--seed=--"],
                                  ["world", "render", "default", "-o=--"], ["plan", "--map=--"]])
def test_option_value_double_dash_is_refused(argv, guard, capsys):
    """argparse (Python < 3.13) turned `--worlds=--` into an empty list: a TypeError traceback."""
    assert "expected one argument" in _one_error(argv, capsys)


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
