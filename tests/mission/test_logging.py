"""Logging, -v/-q on every command, the robot's events through a logger, tables at 80 columns."""

from __future__ import annotations

import argparse
import json
import logging
import re
import shutil

import pytest
import yaml
from rich.console import Console

from mission import logs
from mission.cli import build_parser, main


@pytest.fixture(autouse=True)
def _clean_logging():
    logs.reset()
    yield
    logs.reset()


class Records(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)


@pytest.fixture
def events_records():
    h = Records()
    log = logging.getLogger(logs.EVENTS_LOGGER)
    log.addHandler(h)
    yield h.records
    log.removeHandler(h)


# ------------------------------------------------------------------------------------------ -v / -q


def _parsers(parser, prefix=()):
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, prefix + (name,))


def test_every_command_and_subcommand_takes_v_and_q():
    seen = 0
    for cmd, parser in _parsers(build_parser()):
        opts = {s for a in parser._actions for s in a.option_strings}
        assert {"-v", "--verbose", "-q", "--quiet"} <= opts, cmd
        seen += 1
    assert seen >= 20  # the walk reached the subcommands (world ..., bench ..., run, eval, ...)


@pytest.mark.parametrize("argv, verbose, quiet", [
    (["world", "validate", "default"], 0, False),
    (["-v", "world", "validate", "default"], 1, False),
    (["world", "-v", "validate", "default"], 1, False),
    (["world", "validate", "default", "-v"], 1, False),
    (["-v", "world", "validate", "-v", "default"], 2, False),  # each level's -v counts
    (["world", "validate", "-vv", "default"], 2, False),
    (["-q", "world", "validate", "default"], -1, True),
    (["world", "validate", "--quiet", "default"], -1, True),
    (["-v", "world", "validate", "-q", "default"], -1, True),  # -q wins
    (["-v", "run"], 1, False), (["run", "-v"], 1, False),
    (["run", "--quiet"], -1, True), (["-q", "run"], -1, True),  # run's --quiet of before: the same -q
    (["bench", "planners", "-q"], -1, True), (["eval", "-vv", "--seeds", "1"], 2, False),
])
def test_v_and_q_are_read_at_every_level(argv, verbose, quiet):
    args = build_parser().parse_args(argv)
    assert (args.verbose, args.quiet) == (verbose, quiet)


def test_v_and_q_change_what_world_validate_writes_on_stderr_only(capsys):
    assert main(["world", "validate", "default"]) == 0
    out0, err0 = capsys.readouterr()
    assert "valid" in out0 and err0 == ""
    assert main(["-v", "world", "validate", "default"]) == 0
    out1, err1 = capsys.readouterr()
    assert out1 == out0
    assert re.search(r"DEBUG +mission\.world: .*world\.yaml: loaded in [0-9.]+ s \(138x138 cells\)", err1), err1
    assert main(["world", "validate", "-q", "default"]) == 0
    assert capsys.readouterr() == (out0, "")


def test_q_leaves_errors_only_and_the_default_shows_warnings_and_info(capsys):
    log = logging.getLogger("mission.test")
    assert main(["-q", "world", "validate", "default"]) == 0
    capsys.readouterr()
    log.warning("a warning")
    log.info("an info line")
    log.error("an error")
    err = capsys.readouterr().err
    assert "an error" in err and "a warning" not in err and "an info line" not in err
    assert main(["world", "validate", "default"]) == 0
    capsys.readouterr()
    log.info("an info line")
    log.debug("a debug line")
    logging.getLogger("somelibrary").info("library chatter")
    err = capsys.readouterr().err
    assert "an info line" in err and "a debug line" not in err and "library chatter" not in err
    assert main(["-vv", "world", "validate", "default"]) == 0
    capsys.readouterr()
    log.debug("a debug line")
    logging.getLogger("somelibrary").debug("library chatter")
    err = capsys.readouterr().err
    assert "a debug line" in err and "library chatter" in err


def test_progress_is_off_without_a_terminal_and_with_q(monkeypatch):
    logs.setup(logs.DEFAULT)
    assert not logs.progress_enabled()  # pytest's stderr is no terminal
    with logs.progress("x", 3) as bar:
        assert not bar.shown
        bar.advance(note="drawn nowhere")
    monkeypatch.setattr(Console, "is_terminal", property(lambda self: True))
    assert logs.progress_enabled()
    logs.setup(logs.QUIET)
    assert not logs.progress_enabled()


# ------------------------------------------------------------------------------------------ the events


def test_each_event_and_recovery_is_a_record_with_v_and_none_without(events_records):
    from behaviours import events, recovery
    from mission.tree import init_blackboard

    init_blackboard()
    logs.setup(logs.DEFAULT)
    events.log(None, 1.25, "first")
    recovery.record(None, 2.5, "spin", "stuck")
    assert events_records == []
    logs.setup(logs.VERBOSE)
    events.log(None, 3.0, "second")
    recovery.record(None, 4.0, "back_up", "no progress")
    assert [(r.levelno, r.sim_time, r.entry) for r in events_records] == [
        (logging.INFO, 3.0, "event"), (logging.INFO, 4.0, "recovery")]
    assert events_records[0].getMessage() == "t=   3.00 s  second"
    assert events_records[1].getMessage() == "t=   4.00 s  recovery back_up: no progress"
    # the blackboard's log, the report's source, has all four whatever the logging
    j = events.journal()
    from behaviours import keys

    assert [e for _, e in j.get(keys.EVENTS)] == ["first", "second"]
    assert [k for _, k, _ in j.get(keys.RECOVERIES)] == ["spin", "back_up"]


@pytest.fixture
def short_world(tmp_path):
    """The bundled default world with a 12 s budget: localized (~9 s), the tour planned, then the end."""
    from sim.assets import default_world_path

    src = default_world_path()
    for f in src.parent.iterdir():
        if f.is_file():
            shutil.copy(f, tmp_path / f.name)
    doc = yaml.safe_load(src.read_text())
    doc["time_budget"] = 12.0
    (tmp_path / src.name).write_text(yaml.safe_dump(doc, sort_keys=False))
    return tmp_path / src.name


def test_a_real_run_with_v_logs_every_event_live_and_keeps_stdout_json(short_world, events_records, capsys):
    rc = main(["-v", "run", "--world", str(short_world), "--no-record", "--json"])
    out, err = capsys.readouterr()
    assert rc == 1  # the budget ends it
    report = json.loads(out)  # stdout: the report alone
    logged = [[round(r.sim_time, 2), r.args[1]] for r in events_records if r.entry == "event"]
    assert len(report["events"]) >= 2 and logged == report["events"]
    recoveries = [r for r in events_records if r.entry == "recovery"]
    assert len(recoveries) == len(report["recoveries"]["list"])
    lines = err.splitlines()
    for _, text in report["events"]:  # and on stderr, one line each (not a terminal: plain lines)
        assert sum(1 for line in lines if "behaviours.events: t=" in line and line.endswith(text)) == 1, err
    assert "mission.run: t=" in err  # the status lines off a terminal


# ------------------------------------------------------------------------------------------ tables


def _headers(text: str) -> list[str]:
    """The column names of each heavy-headed table (rich's default box) in ``text``, each joined
    from its lines."""
    out, cols = [], None
    for line in text.splitlines():
        if line.startswith("┏"):
            cols = []
        elif line.startswith("┃") and cols is not None:
            cells = [c.strip() for c in line.strip().strip("┃").split("┃")]
            cols = cols or [[] for _ in cells]
            for acc, c in zip(cols, cells):
                if c:
                    acc.append(c)
        elif line.startswith("┡") and cols is not None:
            out += [" ".join(c) for c in cols]
            cols = None
    return out


def _render(fn, *args) -> str:
    console = Console(width=80, record=True, file=open("/dev/null", "w"))
    fn(*args, console)
    text = console.export_text()
    assert all(len(line) <= 80 for line in text.splitlines()), text
    assert "…" not in text, text  # nothing cut, column names or cells
    return text


def _perception_entry(n, acc_key):
    return {"true": n, "confirmed": n, "matched": n - 1, "false": 1, "missed": 1, "position_error_median_m": 0.034,
            acc_key: 0.5}


def test_the_run_summary_keeps_whole_column_names_at_80_columns():
    from mission.commands.run import _summary

    report = {"success": False, "reason": "time budget exceeded (gargamel not found yet)", "world": "default",
              "sim_time_s": 612.3, "time_budget_s": 600, "wall_time_s": 150.2, "real_time_factor": 4.07,
              "distance_m": 120.4, "collisions": 0,
              "story": {"woman": "anna", "favourite_colour": "green", "coin_in_well": True, "ring_held_colour": None,
                        "final_answer": None},
              "perception": {"faces": _perception_entry(6, "identity_accuracy"),
                             "rings": _perception_entry(5, "colour_accuracy"),
                             "cylinders": _perception_entry(4, "colour_accuracy")}}
    text = _render(_summary, report)
    assert _headers(text) == ["objects", "true", "confirmed", "matched", "false", "missed", "median err (m)",
                              "label acc"]
    assert "cylinders" in text and "confirmed" in text


def test_the_eval_summary_and_the_fault_matrix_keep_whole_column_names_at_80_columns():
    from mission.commands.eval import print_summary, summarize
    from mission.fault_matrix import print_matrix, summarize_cell

    reason = ("time budget exceeded (courting ana; tried: the red ring twice, alternative_goal, other_object; "
              "recoveries: re_ask x2)")
    reports = [{"seed": s, "success": s % 2 == 0, "reason": "ana said yes" if s % 2 == 0 else reason,
                "sim_time_s": 500.0 + s, "real_time_factor": 4.0,
                "perception": {"faces": _perception_entry(6, "identity_accuracy"),
                               "cylinders": _perception_entry(4, "colour_accuracy")}} for s in range(1, 4)]
    summary = summarize(reports)
    summary.update(engine="local", jobs=2, ray_address=None, run_now=3, resumed=0, wall_time_s=10.0,
                   missions_per_hour=1080.0, sim_seconds_per_wall_second=150.0)
    records = [{"job": {"world": "generated", "seed": r["seed"]}, "report": r} for r in reports]
    text = _render(print_summary, summary, records, None)
    assert _headers(text) == ["mission", "result", "sim time (s)", "RTF", "reason",
                              "objects", "true", "confirmed", "matched", "false", "missed",
                              "median of median err (m)", "label acc (mean)"]
    assert "alternative_goal" in text and "re_ask x2)" in text  # the long reason wrapped, not cut

    def cell_run(seed, ok):
        return {"seed": seed, "success": ok, "reason": "eva said yes" if ok else reason, "sim_time_s": 600.0,
                "stopped_by_run_loop": False, "recoveries": {"counts": {"alternative_goal": 3, "replan": 12}},
                "faults": {"spec": "x", "counts": {}}}
    nominal = {1: cell_run(1, True), 2: cell_run(2, True)}
    cells = [summarize_cell("camera_dropout", "camera_dropout=0.5", [cell_run(1, True), cell_run(2, False)], nominal),
             summarize_cell("nominal", "none", list(nominal.values()), nominal)]
    text = _render(print_matrix, cells)
    assert _headers(text) == ["cell", "success", "rate [Wilson 95 %]", "hangs", "crashes", "extra sim time (s)",
                              "recoveries", "most common failure"]


def test_rich_alone_would_cut_the_names_the_fit_table_keeps():
    """The check above can fail: rich's plain Table at 80 columns cuts 'confirmed' and 'cylinders'."""
    from rich.table import Table

    from mission.tables import fit_table

    def draw(make, console):
        t = make("objects", "true", "confirmed", "matched", "false", "missed", "median err (m)", "label acc")
        t.add_row("cylinders", "4", "4", "3", "1", "1", "0.034", "50%")
        console.print(t)

    console = Console(width=80, record=True, file=open("/dev/null", "w"))
    draw(Table, console)
    plain = console.export_text()
    assert "confirm…" in plain and "cylinde…" in plain
    assert "confirmed" in _render(lambda c: draw(fit_table, c))
