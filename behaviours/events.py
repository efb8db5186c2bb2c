"""The robot's event log (``keys.EVENTS``): what it did and decided, stamped in simulated time.

Every entry goes through the blackboard's ``set()`` (never an in-place append), so py_trees'
activity stream, and a recorder listening to it, sees each one with its writer.
"""

from __future__ import annotations

from behaviours import keys


def log(bb, now: float, text: str) -> None:
    """Append ``(now, text)`` to ``keys.EVENTS`` (the client needs WRITE access to it)."""
    bb.set(keys.EVENTS, [*bb.get(keys.EVENTS), (float(now), str(text))])
