"""``Attempts`` (retries spaced in simulated time, set aside, taken up again, given up with what
was tried), with the bookkeeping of attempts on the blackboard (``keys.ATTEMPTS``). The story's
conditions and actions are node types with ports (``story.nodes``).

No single failed step ends a target: a failed job tries again later (spaced in simulated time,
never on the next tick), meanwhile the robot does whatever else it can; after a few failures the
target is set aside, and it comes back when something new is known (new detections of it, more of
the arena explored, a closer look at it) or when nothing else is left to try. Only after several
such rounds is it given up, with a reason that names what was tried.
"""

from __future__ import annotations

import logging

from typing import Callable

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected
from behaviours.keys import STORY_KEYS

Access = py_trees.common.Access
Status = py_trees.common.Status

ATTEMPTS = 3  # failures of one job for one target in a round before it is set aside
ROUNDS = 3  # rounds (set aside, taken up again) before a target is given up for good
BACKOFF = (3.0, 20.0)  # s before the next try: first, at most (doubling)
ASIDE_MIN = 10.0  # s a target stays set aside at least, whatever new is known


def log(bb, robot, text: str, *, level: int = logging.INFO) -> None:
    events.log(bb, robot.now(), text, level=level)


def _declare(bb, writes: tuple[str, ...]) -> None:
    """WRITE access to ``writes``, READ to the rest of ``STORY_KEYS`` (a callback of the story may
    read any of them)."""
    unknown = [k for k in writes if k not in STORY_KEYS]
    if unknown:
        raise ValueError(f"writes: {unknown[0]!r} is not one of the story's keys (behaviours.keys.STORY_KEYS)")
    for k in STORY_KEYS:
        bb.register_key(key=k, access=Access.WRITE if k in writes else Access.READ)


class Attempts(Connected, py_trees.decorators.Decorator):
    """Retries the child for its target (``target(bb)``), spaced in simulated time; sets the target
    aside after ``limit`` failures; takes it up again when something new is known; gives it up
    (``give_up(bb, robot, target, reason)``, which changes the story so that the job's guard no
    longer holds) after ``rounds`` rounds, the reason naming what was tried.

    The bookkeeping lives on the blackboard (``keys.ATTEMPTS``, one entry per job and target):
    failures in this round and in all, the reasons, the time of the next try, the round, whether
    the target is set aside and what was known then (``signature``). While a try must wait or the
    target is set aside, the decorator is FAILURE without ticking the child, so lower jobs
    (exploring, looking again) run meanwhile. Each failure records a recovery: ``retry_later``
    (or ``re_pick`` after a pick that found no ring on the hook), ``set_aside``, ``reconsider``.

    Args:
        job: what its attempt records are keyed by (``job|target``); the node's name without.
        subject: callable of the blackboard -> the tracked object the target is about (its new
            detections bring a set-aside target back; a closer look goes there), or None.
        writes: the keys ``give_up`` sets (declared WRITE, with ``keys.ATTEMPTS``; the others of
            ``STORY_KEYS`` READ).
    """

    def __init__(self, name: str, child, target: Callable, give_up: Callable, *, writes: tuple[str, ...],
                 limit: int = ATTEMPTS, rounds: int = ROUNDS, subject: Callable | None = None,
                 backoff: tuple[float, float] = BACKOFF, final: Callable[[str], bool] | None = None,
                 job: str | None = None):
        super().__init__(name=name, child=child)
        self.job = job or name  # the key of its attempt records (the node's name unless given)
        self.final = final  # reason -> True where trying again cannot help (no coins left)
        self.target, self.give_up, self.limit, self.rounds = target, give_up, limit, rounds
        self.subject = subject
        self.backoff = backoff
        self.bb = self.attach_blackboard_client(name=name)
        _declare(self.bb, (keys.ATTEMPTS, *writes))

    def key(self, target) -> str:
        return f"{self.job}|{target}"

    def signature(self) -> tuple:
        """What the robot knows that could make a set-aside target worth another try."""
        bb = self.bb
        subj = self.subject(bb) if self.subject is not None else None
        return (len(bb.get(keys.FACES)), len(bb.get(keys.RINGS)), len(bb.get(keys.CYLINDERS)),
                bb.get(keys.EXPLORE_INDEX), bool(bb.get(keys.EXPLORED)), getattr(subj, "count", None))

    def tick(self):
        gate = self._gate()
        if gate is not None:
            self.feedback_message = gate
            if self.status == Status.RUNNING:
                self.stop(Status.FAILURE)
            self.status = Status.FAILURE
            yield self
            return
        yield from super().tick()

    def _gate(self) -> str | None:
        """Why the child must not run now (waiting to retry, set aside), or None."""
        if self.status == Status.RUNNING or not self.connected:
            return None
        t = self.target(self.bb)
        entries = self.bb.get(keys.ATTEMPTS)
        e = entries.get(self.key(t))
        if e is None:
            return None
        now = self.robot.now()
        if e["aside"]:
            new = self.signature() != tuple(e["signature"])
            if not (new and now - e["aside_since"] >= ASIDE_MIN):
                return f"set aside since {e['aside_since']:.0f} s ({e['reasons'][-1]}): waits for something new"
            update_entry(self.bb, self.key(t), aside=False, failures=0, not_before=now)
            recovery.record(self.bb, now, "reconsider", f"{self.name} for {t}: something new is known")
            log(self.bb, self.robot, f"{self.name} for {t}: taken up again (something new is known)")
            return None
        if now < e["not_before"]:
            return f"next try at {e['not_before']:.0f} s (after: {e['reasons'][-1]})"
        return None

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.FAILURE:
            self._failed(self.target(self.bb), self._reason(self.decorated))
        elif status == Status.SUCCESS:  # done: a later job for the same target starts afresh
            forget(self.bb, self.key(self.target(self.bb)))
        return status

    def _failed(self, t, reason: str) -> None:
        now = self.robot.now()
        k = self.key(t)
        e = dict(self.bb.get(keys.ATTEMPTS).get(k) or {"failures": 0, "total": 0, "reasons": [], "rounds": 0,
                                                        "aside": False, "aside_since": None, "signature": None,
                                                        "not_before": now, "misses": 0, "relooked": -1})
        e["failures"] += 1
        e["total"] += 1
        e["reasons"] = e["reasons"] + [reason]
        if "no ring on the hook" in reason:
            e["misses"] += 1
        subj = self.subject(self.bb) if self.subject is not None else None
        sid = None if subj is None else str(getattr(subj, "id", None))
        if sid is not None:
            e["by_subject"] = {**e.get("by_subject", {}), sid: e.get("by_subject", {}).get(sid, 0) + 1}
        log(self.bb, self.robot, f"{self.decorated.name} failed for {t}: {reason}", level=logging.WARNING)
        if self.final is not None and self.final(reason):
            forget(self.bb, k)
            self.give_up(self.bb, self.robot, t, f"{reason}: nothing to try again")
            return
        if e["failures"] >= self.limit and sid is not None and self._switch(k, e, subj):
            return
        if e["failures"] >= self.limit:
            e["rounds"] += 1
            if e["rounds"] >= self.rounds:
                forget(self.bb, k)
                self.give_up(self.bb, self.robot, t, tried(e))
                return
            subj = self.subject(self.bb) if self.subject is not None else None
            e.update(aside=True, aside_since=now, signature=list(self.signature()),
                     where=None if subj is None else (tuple(subj.position), None if subj.approach is None
                                                      else tuple(subj.approach)))
            recovery.record(self.bb, now, "set_aside", f"{self.name} for {t}: {e['failures']} failures ({reason})")
            log(self.bb, self.robot, f"{self.name} for {t}: set aside after {e['failures']} failures", level=logging.WARNING)
        else:
            wait = min(self.backoff[0] * 2 ** (e["failures"] - 1), self.backoff[1])
            e["not_before"] = now + wait
            kind = "re_pick" if "no ring on the hook" in reason else "retry_later"
            recovery.record(self.bb, now, kind, f"{self.name} for {t}: {reason}; next try in {wait:g} s")
        update_entry(self.bb, k, **e)

    def _switch(self, k: str, e: dict, failed) -> bool:
        """A round of failures at one object, and another object for the same target has been
        tried in fewer rounds (``least_tried``): try that one next (after the first backoff)
        instead of setting the target aside; True when it does."""
        update_entry(self.bb, k, **e)
        other = self.subject(self.bb)
        fails = e["by_subject"]
        if other is None or str(getattr(other, "id", None)) == str(failed.id) or \
                fails.get(str(getattr(other, "id", None)), 0) // self.limit >= fails[str(failed.id)] // self.limit:
            return False
        now = self.robot.now()
        e = dict(e, failures=0, not_before=now + self.backoff[0])
        update_entry(self.bb, k, **e)
        x, y = other.position[0], other.position[1]
        recovery.record(self.bb, now, "other_object", f"{self.name} for {self.target(self.bb)}: "
                                                      f"{fails[str(failed.id)]} failures at one, another at ({x:.2f}, {y:.2f})")
        log(self.bb, self.robot, f"{self.name} for {self.target(self.bb)}: trying the other one at ({x:.2f}, {y:.2f})", level=logging.WARNING)
        return True

    @staticmethod
    def _reason(node) -> str:
        for n in node.iterate():  # the deepest node that failed of itself (not because a child did)
            if n.status == Status.FAILURE and n.feedback_message and \
                    not any(c.status == Status.FAILURE for c in n.children):
                return n.feedback_message
        return node.feedback_message or "failed"


def forget(bb, key: str) -> None:
    """Drop a job's attempts for a target (done, or given up: a later job starts afresh)."""
    if key in bb.get(keys.ATTEMPTS):
        entries = dict(bb.get(keys.ATTEMPTS))
        entries.pop(key)
        bb.set(keys.ATTEMPTS, entries)


def update_entry(bb, key: str, **fields) -> None:
    entries = dict(bb.get(keys.ATTEMPTS))
    e = dict(entries.get(key) or {})
    e.update(fields)
    entries[key] = e
    bb.set(keys.ATTEMPTS, entries)


def tried(entry: dict) -> str:
    """What was tried, for a give-up reason: 'tried 9 times in 3 rounds: no ring on the hook x5, ...'."""
    reasons = entry["reasons"]
    counts: dict[str, int] = {}
    for r in reasons:
        short = r.split(" (")[0]
        counts[short] = counts.get(short, 0) + 1
    what = ", ".join(f"{r} x{n}" if n > 1 else r for r, n in counts.items())
    return f"tried {entry['total']} times in {entry['rounds']} rounds: {what}"


def pending(bb, now: float) -> list[str]:
    """Jobs waiting to try again (not set aside): the story is not stuck while there are any."""
    return [k for k, e in bb.get(keys.ATTEMPTS).items() if not e["aside"] and e["not_before"] > now]


def set_aside(bb) -> list[str]:
    return [k for k, e in bb.get(keys.ATTEMPTS).items() if e["aside"]]


def is_aside(bb, job: str, target) -> bool:
    e = bb.get(keys.ATTEMPTS).get(f"{job}|{target}")
    return bool(e and e["aside"])


def reconsider_all(bb, robot, why: str) -> int:
    """Take every set-aside target up again (nothing else is left to try); how many."""
    entries = dict(bb.get(keys.ATTEMPTS))
    n = 0
    for k, e in entries.items():
        if e["aside"]:
            entries[k] = {**e, "aside": False, "failures": 0, "not_before": robot.now()}
            recovery.record(bb, robot.now(), "reconsider", f"{k.replace('|', ' for ')}: {why}")
            n += 1
    bb.set(keys.ATTEMPTS, entries)
    if n:
        log(bb, robot, f"{n} set-aside target(s) taken up again: {why}")
    return n
