"""Logging and progress of the ``mission`` commands: the standard library's ``logging`` through
rich's handler, on stderr; progress bars (rich.progress) on stderr. Results go to stdout.

``setup(verbosity)`` is called once by the command line (``mission.cli.main``) from the ``-v``/
``-q`` options every command and subcommand accepts:

==========  =====================  =========================  ===================================
verbosity   libraries' loggers     ``mission.*`` (commands)   ``behaviours.events`` (robot's log)
==========  =====================  =========================  ===================================
-q (-1)     ERROR                  ERROR                      ERROR (hidden: events are INFO)
default 0   WARNING                INFO                       WARNING (hidden)
-v (1)      INFO                   DEBUG                      INFO: each event and recovery, live
-vv (2)     DEBUG                  DEBUG                      DEBUG
==========  =====================  =========================  ===================================

Progress bars and the live status of ``mission run`` show only when stderr is a terminal and
not with ``-q`` (``progress_enabled()``); elsewhere ``progress()`` hands out a bar that draws
nothing. The one-line input errors (``mission: error: ...``) are printed by the command line
itself, not logged: their format is a contract.
"""

from __future__ import annotations

import logging
import sys
from contextlib import contextmanager
from typing import Iterator

#: the robot's events and recoveries (``behaviours.events``, written beside the blackboard's log)
EVENTS_LOGGER = "behaviours.events"

QUIET, DEFAULT, VERBOSE, DEBUG = -1, 0, 1, 2

_LEVELS = {  # verbosity -> (root, mission, events)
    QUIET: (logging.ERROR, logging.ERROR, logging.ERROR),
    DEFAULT: (logging.WARNING, logging.INFO, logging.WARNING),
    VERBOSE: (logging.INFO, logging.DEBUG, logging.INFO),
    DEBUG: (logging.DEBUG, logging.DEBUG, logging.DEBUG),
}

_state: dict = {"verbosity": DEFAULT, "console": None, "handler": None}


class _StderrHandler(logging.StreamHandler):
    """A plain handler on whatever ``sys.stderr`` is when a record comes (tests swap it)."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def console():
    """The stderr console that the log handler and the progress bars share (so log lines are
    printed above a live bar, not through it)."""
    if _state["console"] is None:
        from rich.console import Console

        _state["console"] = Console(stderr=True)
    return _state["console"]


def verbosity() -> int:
    return _state["verbosity"]


def setup(level: int = DEFAULT) -> None:
    """Configure logging for a command: rich's handler on the root logger (stderr; off a terminal a
    plain one-line-per-record handler), and the levels of the table above. Called again, it replaces what it set before (tests call ``main`` often)."""
    from rich.console import Console
    from rich.logging import RichHandler

    level = max(QUIET, min(DEBUG, int(level)))
    _state["verbosity"] = level
    _state["console"] = Console(stderr=True)
    root = logging.getLogger()
    if _state["handler"] is not None:
        root.removeHandler(_state["handler"])
    if _state["console"].is_terminal:
        handler = RichHandler(console=_state["console"], show_time=False, show_path=level >= DEBUG, markup=False,
                              rich_tracebacks=False, keywords=[])
        handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
    else:  # a pipe or a file: the same fields, one line each (rich would wrap and pad them to 80 columns)
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(levelname)-8s %(name)s: %(message)s"))
    root.addHandler(handler)
    _state["handler"] = handler
    root_level, mission_level, events_level = _LEVELS[level]
    root.setLevel(root_level)
    logging.getLogger("mission").setLevel(mission_level)
    logging.getLogger(EVENTS_LOGGER).setLevel(events_level)


def reset() -> None:
    """Undo ``setup`` (tests)."""
    if _state["handler"] is not None:
        logging.getLogger().removeHandler(_state["handler"])
    for name in ("mission", EVENTS_LOGGER):
        logging.getLogger(name).setLevel(logging.NOTSET)
    logging.getLogger().setLevel(logging.WARNING)
    _state.update(verbosity=DEFAULT, console=None, handler=None)


def worker_setup() -> None:
    """In a worker process of ``mission eval`` (forked with the parent's logging): no events
    (many missions at once would interleave), warnings and errors plainly on stderr."""
    root = logging.getLogger()
    for h in list(root.handlers):
        if h is _state["handler"]:
            root.removeHandler(h)
    _state.update(handler=None, console=None)
    plain = logging.StreamHandler(sys.__stderr__)
    plain.setFormatter(logging.Formatter("mission worker: %(levelname)s %(name)s: %(message)s"))
    root.addHandler(plain)
    _state["handler"] = plain
    root.setLevel(max(root.level, logging.WARNING))
    for name in ("mission", EVENTS_LOGGER):
        logging.getLogger(name).setLevel(max(logging.getLogger(name).getEffectiveLevel(), logging.WARNING))


def progress_enabled() -> bool:
    """Progress is drawn on a terminal only, and never with -q."""
    return _state["verbosity"] > QUIET and console().is_terminal


class Bar:
    """One progress bar: ``advance(n, note)``, ``update(completed=..., total=..., note=...)``.
    The disabled bar (not a terminal, -q) accepts the same calls and draws nothing."""

    def __init__(self, progress=None, task=None):
        self._progress, self._task = progress, task

    @property
    def shown(self) -> bool:
        return self._progress is not None

    def advance(self, n: float = 1.0, note: str | None = None) -> None:
        if self._progress is not None:
            kw = {} if note is None else {"note": note}
            self._progress.update(self._task, advance=n, **kw)

    def update(self, *, completed: float | None = None, total: float | None = None, note: str | None = None,
               **fields) -> None:
        if self._progress is not None:
            kw = dict(fields)
            if completed is not None:
                kw["completed"] = completed
            if total is not None:
                kw["total"] = total
            if note is not None:
                kw["note"] = note
            self._progress.update(self._task, **kw)


def progress_columns(unit: str = ""):
    """The default columns: what, bar, done/total, elapsed, and the note of the last step."""
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    return (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn(unit) if unit else TextColumn(""), TimeElapsedColumn(), TextColumn("{task.fields[note]}"))


@contextmanager
def progress(description: str, total: float | None, *, unit: str = "", columns=None,
             **fields) -> Iterator[Bar]:
    """A progress bar on stderr for the ``with`` block (nothing drawn when ``progress_enabled()``
    is false); the bar disappears when the block ends. Print results after the block: stdout is
    not redirected above the bar (rich would send it to stderr), log lines are."""
    if not progress_enabled():
        yield Bar()
        return
    from rich.progress import Progress

    with Progress(*(columns or progress_columns(unit)), console=console(), transient=True,
                  redirect_stdout=False) as p:
        task = p.add_task(description, total=total, note="", **fields)
        yield Bar(p, task)
