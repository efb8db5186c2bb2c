"""The robot's logs: events (``keys.EVENTS``: what it did and decided) and recoveries
(``keys.RECOVERIES``, see ``behaviours.recovery``), stamped in simulated time.

A log is written by many nodes but decides nothing, so no node declares write access to it: every
entry goes through the journal, the one blackboard client that writes the logs (``journal()``),
always with ``set()`` (never an in-place append), so py_trees' activity stream, and a recorder
listening to it, sees each entry. Nodes that decide by the logs (the time budget's summary) declare
read access like any other reader.
"""

from __future__ import annotations

import py_trees

from behaviours import keys

JOURNAL = "Journal"  # the name of the logs' writer on the blackboard
_journal: py_trees.blackboard.Client | None = None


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
