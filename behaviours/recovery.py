"""Recoveries are explicit and counted (as in Nav2's behaviour-tree tests): every recovery the
robot side runs is recorded on the blackboard as ``(sim time, kind, trigger)`` through ``set()``
by the journal (``behaviours.events``: the one writer of the logs), so py_trees' activity stream
(and the report) sees each one.

Kinds (one word each, so they can be counted):

``replan``, ``back_up``, ``spin``, ``wait``, ``clear_costmap`` (the approach's ladder);
``alternative_goal`` (another approach, viewing or pick pose); ``other_object`` (another object
of the same kind for the same target: the other ring of her colour); ``retry_later`` (a failed job waits,
then tries again); ``set_aside`` / ``reconsider`` (a target put aside for a while, and taken up
again when something new is known); ``relocalize`` (the scan stopped matching the map);
``re_look`` / ``re_pick`` (a pick that missed); ``ring_lost`` (the hook's load went); ``re_toss``
(a coin outside the well); ``re_ask`` (an unclear or missing answer); ``reposition`` (silence: the person does not hear the
robot where it stands, so it moves to where she last answered, or in front of her face and
closer, before it asks again: ``behaviours.converse``); ``rehang`` (a ring hung back
on its peg, for a later woman, instead of being dropped on the floor).
"""

from __future__ import annotations

import logging
from collections import Counter

from behaviours import keys
from behaviours.events import announce, journal

KINDS = ("replan", "back_up", "spin", "wait", "clear_costmap", "alternative_goal", "other_object", "retry_later", "set_aside",
         "reconsider", "relocalize", "re_look", "re_pick", "ring_lost", "re_toss", "re_ask", "reposition",
         "rehang")


def record(bb, now: float, kind: str, trigger: str) -> None:
    """Append one recovery to ``keys.RECOVERIES`` (through the journal; ``bb``, the caller's
    blackboard client, needs no access to the log)."""
    if kind not in KINDS:
        raise ValueError(f"recovery kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    j = journal()
    j.set(keys.RECOVERIES, tuple(j.get(keys.RECOVERIES)) + ((float(now), kind, str(trigger)),))
    announce(now, f"recovery {kind}: {trigger}", entry="recovery", level=logging.WARNING)


def counts(recoveries) -> dict[str, int]:
    """How many recoveries of each kind (kinds that never ran are left out)."""
    return dict(sorted(Counter(kind for _, kind, _ in recoveries).items()))
