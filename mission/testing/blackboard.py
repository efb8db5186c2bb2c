"""A fresh blackboard for each test, and the blackboard's writes by writer.

py_trees' blackboard is global: ``fresh_blackboard()`` clears it, puts every mission key's default
on it (``mission.tree.init_blackboard``) and returns a client that may write every key.
``BlackboardWrites`` reads py_trees' activity stream, which names the client (the node) behind
every write: ``writes.by("Pick the nearest match")``, ``writes.of(keys.WOMAN)``,
``writes.assert_wrote("Pick the nearest match", keys.WOMAN, "anna")``,
``writes.assert_only_writers(keys.WOMAN, {"Pick the nearest match"})``.
"""

from __future__ import annotations

from dataclasses import dataclass

import py_trees

from behaviours import keys

WRITE_KINDS = (py_trees.blackboard.ActivityType.WRITE.value, py_trees.blackboard.ActivityType.INITIALISED.value)
_ANY = object()


def fresh_blackboard(name: str = "test") -> py_trees.blackboard.Client:
    """Clear the blackboard, put the mission's defaults on it and return a client (``name``) that
    may read and write every key of ``behaviours.keys.ALL``."""
    from mission.tree import init_blackboard

    py_trees.blackboard.Blackboard.disable_activity_stream()
    init_blackboard()
    client = py_trees.blackboard.Client(name=name)
    for k in keys.ALL:
        client.register_key(key=k, access=py_trees.common.Access.WRITE)
    return client


@dataclass(frozen=True)
class Write:
    """One write: at which tick (None: before ``tick_until`` marked one), by which client, the key,
    the value before and after."""

    tick: int | None
    writer: str
    key: str
    previous: object
    value: object


class BlackboardWrites:
    """Records the blackboard's writes, with their writers, from py_trees' activity stream (which
    it enables; ``close()`` disables it). ``tick_until(..., writes=this)`` groups them by tick;
    ``collect()`` takes what the stream holds so far (every query does)."""

    def __init__(self):
        py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=10 ** 7)
        py_trees.blackboard.Blackboard.activity_stream.clear()
        self.writes: list[Write] = []
        self._tick: int | None = None

    def collect(self) -> list[Write]:
        stream = py_trees.blackboard.Blackboard.activity_stream
        if stream is not None:
            for item in stream.data:
                if item.activity_type in WRITE_KINDS:
                    self.writes.append(Write(self._tick, item.client_name, item.key, item.previous_value,
                                             item.current_value))
            stream.clear()
        return self.writes

    def mark(self, tick: int) -> None:
        """The writes from now on belong to tick ``tick``."""
        self.collect()
        self._tick = tick

    def close(self) -> None:
        self.collect()
        py_trees.blackboard.Blackboard.disable_activity_stream()

    def by(self, writer: str) -> list[Write]:
        """The writes of the client (node) ``writer``, in order."""
        return [w for w in self.collect() if w.writer == writer]

    def of(self, key: str) -> list[Write]:
        """The writes of ``key``, in order."""
        return [w for w in self.collect() if w.key == key]

    def writers(self, key: str) -> set[str]:
        return {w.writer for w in self.of(key)}

    def assert_wrote(self, writer: str, key: str, value=_ANY) -> Write:
        """``writer`` wrote ``key`` (its last write of it has ``value``, if given); returns that write."""
        mine = [w for w in self.of(key) if w.writer == writer]
        if not mine:
            raise AssertionError(f"{writer!r} did not write {key} (its writers: {sorted(self.writers(key)) or 'none'})")
        if value is not _ANY and mine[-1].value != value:
            raise AssertionError(f"{writer!r} wrote {key} = {mine[-1].value!r}, expected {value!r}")
        return mine[-1]

    def assert_not_written(self, key: str, *, by: str | None = None) -> None:
        got = [w for w in self.of(key) if by is None or w.writer == by]
        if got:
            raise AssertionError(f"{key} was written by {got[0].writer!r} at tick {got[0].tick} "
                                 f"(= {got[0].value!r}), expected no write{'' if by is None else ' by ' + repr(by)}")

    def assert_only_writers(self, key: str, writers) -> None:
        """Nobody but ``writers`` wrote ``key``."""
        extra = self.writers(key) - set(writers)
        if extra:
            raise AssertionError(f"{key} was also written by {sorted(extra)} (expected only {sorted(writers)})")
