"""The robot's logs: events (``keys.EVENTS``: what it did and decided) and recoveries
(``keys.RECOVERIES``, see ``behaviours.recovery``), stamped in simulated time.

A log is written by many nodes but decides nothing, so no node declares write access to it: every
entry goes through the journal, the one blackboard client that writes the logs (``journal()``),
always with ``set()`` (never an in-place append), so py_trees' activity stream, and a recorder
listening to it, sees each entry. Nodes that decide by the logs (the time budget's summary) declare
read access like any other reader.

An event has a level (``logging``'s INFO, WARNING for a failure or a recovery, ERROR for a failed
mission): an entry is an ``Event``, a ``(time, text)`` pair that carries it as ``level``.

Each entry also goes to the standard library logger ``behaviours.events`` (``LOGGER``) at INFO,
with its simulated time (``record.sim_time``) and kind (``record.entry``: ``event`` or
``recovery``), so a command can show the log live (``mission -v run``); the logger decides
nothing and the blackboard's log stays the record.
"""

from __future__ import annotations

import logging

import py_trees

from behaviours import keys

JOURNAL = "Journal"  # the name of the logs' writer on the blackboard
_journal: py_trees.blackboard.Client | None = None
LOGGER = logging.getLogger(__name__)


def journal() -> py_trees.blackboard.Client:
    """The blackboard client that writes the logs (made again after the blackboard is cleared)."""
    global _journal
    c = _journal
    if c is None or c.unique_identifier not in py_trees.blackboard.Blackboard.clients:
        c = py_trees.blackboard.Client(name=JOURNAL)
        for k in (keys.EVENTS, keys.RECOVERIES):
            c.register_key(key=k, access=py_trees.common.Access.WRITE)
        _journal = c
    return c


class Event(tuple):
    """One event: the pair ``(time, text)`` (it unpacks, compares and serializes as the pair) with
    its ``level`` (``logging.INFO``, ``WARNING``, ``ERROR``)."""

    def __new__(cls, now: float, text: str, level: int = logging.INFO):
        e = super().__new__(cls, (float(now), str(text)))
        e.level = int(level)
        return e

    def __getnewargs__(self):
        return (self[0], self[1], self.level)


def log(bb, now: float, text: str, *, level: int = logging.INFO) -> None:
    """Append the ``Event`` ``(now, text)`` at ``level`` to ``keys.EVENTS`` (through the journal;
    ``bb``, the caller's blackboard client, needs no access to the log). ``level``: WARNING for a
    failure or a recovery, ERROR for a failed mission."""
    j = journal()
    j.set(keys.EVENTS, [*j.get(keys.EVENTS), Event(now, text, level)])
    announce(now, text, level=level)


def announce(now: float, text: str, *, entry: str = "event", level: int = logging.INFO) -> None:
    """One entry of the logs to ``LOGGER`` (INFO, whatever its level, which the record carries as
    ``record.level``: the command line shows the log with ``-v`` only; nothing done when nobody
    listens)."""
    if LOGGER.isEnabledFor(logging.INFO):
        LOGGER.info("t=%7.2f s  %s", float(now), text, extra={"sim_time": float(now), "entry": entry, "level": level})
