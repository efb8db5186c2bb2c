"""The robot's logs: events (``keys.EVENTS``: what it did and decided) and recoveries
(``keys.RECOVERIES``, see ``behaviours.recovery``), stamped in simulated time.

A log is written by many nodes but decides nothing, so no node declares write access to it: every
entry goes through the journal, the one blackboard client that writes the logs (``journal()``),
always with ``set()`` (never an in-place append), so py_trees' activity stream, and a recorder
listening to it, sees each entry. Nodes that decide by the logs (the time budget's summary) declare
read access like any other reader.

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


def log(bb, now: float, text: str) -> None:
    """Append ``(now, text)`` to ``keys.EVENTS`` (through the journal; ``bb``, the caller's
    blackboard client, needs no access to the log)."""
    j = journal()
    j.set(keys.EVENTS, [*j.get(keys.EVENTS), (float(now), str(text))])
    announce(now, text)


def announce(now: float, text: str, *, entry: str = "event") -> None:
    """One entry of the logs to ``LOGGER`` (INFO; nothing done when nobody listens)."""
    if LOGGER.isEnabledFor(logging.INFO):
        LOGGER.info("t=%7.2f s  %s", float(now), text, extra={"sim_time": float(now), "entry": entry})
