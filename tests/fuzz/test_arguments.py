"""Argument lists, fuzzed (see ``tests/fuzz/__init__.py``): for every subcommand, lists with exactly
one bad fragment (the fault spec included), and random lists; then the bugs the fuzz found in
reading arguments, as plain tests."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.cli import build_parser, main

from fuzz.harness import BAD_PARAMS, BAD_RULES, FUZZ, PREFIX, HeavyWorkStarted, assert_clean_error, call, one_error


# ------------------------------------------------------------------------------------------ argument lists

# option -> kind of value (None: a flag); "required" lists the options a command needs
SPECS = {
    ("run",): dict(opts={"--world": "world", "--seed": "seed", "--noise": ("none", "default", "harsh"),
                         "--gui": None, "--report": "outdir", "--quiet": None, "--json": None,
                         "--params": "params", "--substitute": "rules"}),
    ("eval",): dict(opts={"--seeds": "seeds", "--jobs": "jobs", "--noise": ("none", "default", "harsh"),
                          "-o": "outfile_json", "--keep-worlds": "outdir", "--matrix": None, "--cells": "cells",
                          "--params": "params", "--substitute": "rules"},
                    required=["--seeds"]),
    ("tree",): dict(opts={"--format": ("dot", "svg", "png", "ascii"), "-o": "outfile_tree"}),
    ("world", "validate"): dict(pos=["world"]),
    ("world", "render"): dict(pos=["world"], opts={"-o": "outfile_png"}, required=["-o"]),
    ("world", "generate"): dict(opts={"--seed": "seed", "-o": "outdir"}, required=["--seed", "-o"]),
    ("world", "check"): dict(pos=["world"], opts={"--json": None}),
    ("world", "schema"): dict(opts={"-o": "outfile_json"}),
    ("drive",): dict(opts={"--world": "world", "--commands": "commands", "--frames": "outdir", "--seed": "seed",
                           "--noise": ("none", "default", "harsh"), "--gui": None, "--json": None},
                     required=["--commands"]),
    ("plan",): dict(opts={"--map": "map", "--start": "pose", "--goal": "pose", "--planner": ("grid", "lattice"),
                          "--headings": ("8", "16"), "--json": None}, required=["--map", "--start", "--goal"]),
    ("perceive",): dict(opts={"--world": "world", "--seed": "seed", "--noise": ("none", "default"), "--json": None,
                              "--params": "params"}),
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
    "commands": ["0.2,0,1", "0.1,0.5,2;0,0,0.5"], "map": ["_bases/default/map.yaml", "default"],
    "pose": ["0,0,0", "0.1,-0.6,1.5", "-1,0.5,0"], "indir": ["_bases"], "runs": ["5", "9"],
    "seconds": ["1", "30.5"], "count": ["0", "3", "1000"], "updates": ["50", "80"], "metres": ["1", "5.5"],
    "worlds": ["1", "4"], "trials": ["1", "3"], "frames": ["50", "60"],
    "params": ["_bases/params/good.yaml", "_bases/params/empty.yaml"],
    "rules": ["_bases/rules/good.yaml", "_bases/rules/good.json"],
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
    "params": ["nope.yaml", "_bases", "/dev/null", "a\x00b.yaml", ""] + [  # and the bad files (conftest: bases)
        f"_bases/params/bad-{i}.yaml" for i in range(len(BAD_PARAMS))],
    "rules": ["nope.yaml", "_bases", "/dev/null", "a\x00b.yaml", ""] + [  # and the bad files (conftest: bases)
        f"_bases/rules/bad-{i}.yaml" for i in range(len(BAD_RULES))],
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
    if ["--planner", "grid"] in groups:  # plan: --headings goes with the lattice planner only
        groups = [g for g in groups if g[:1] != ["--headings"]]
    if ["--matrix"] in groups:  # eval: no --substitute with the fault matrix (a second error)
        groups = [g for g in groups if g[:1] != ["--substitute"]]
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
# (each bug the fuzz found in reading arguments, as a plain test)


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
        assert phrase in one_error(argv, capsys), argv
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
    assert phrase in one_error(argv, capsys)


def test_argparse_errors_are_mission_error_lines_naming_the_command(capsys):
    line = one_error(["world", "validate"], capsys)
    assert line == "mission: error: world validate: the following arguments are required: file"
    line = one_error(["world", "validate", "default", "x\ny"], capsys)
    assert line == "mission: error: unrecognized arguments: x\\ny"
    assert "run: argument --seed: invalid int value: 'x'" in one_error(["run", "--seed", "x"], capsys)


@pytest.mark.parametrize("group, needle", [(["world"], "validate"), (["bench"], "planners"), ([], "COMMAND")])
def test_a_command_group_alone_shows_its_help_and_exits_2(group, needle, capsys):
    assert main(group) == 2
    out, err = capsys.readouterr()
    assert err == "" and out.startswith(f"usage: mission {' '.join(group)}".rstrip()) and needle in out


def test_lattice_goals_world_default_is_the_bundled_world(guard, capsys):
    with pytest.raises(HeavyWorkStarted):  # it got past loading the world
        main(["bench", "lattice-goals", "--world", "default", "--trials", "1"])


@pytest.mark.parametrize("argv", [["bench", "exploration", "--worlds=--"], ["run", "--seed=--"],
                                  ["world", "render", "default", "-o=--"], ["plan", "--map=--"]])
def test_option_value_double_dash_is_refused(argv, guard, capsys):
    """argparse (Python < 3.13) turned `--worlds=--` into an empty list: a TypeError traceback."""
    assert "expected one argument" in one_error(argv, capsys)
