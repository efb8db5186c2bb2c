"""A flight recording read back: the tree's structure, each tick's node statuses, the blackboard
as it was at any tick, the logs; what ``mission replay``, ``mission diff`` and ``mission why`` use.
Only robot-side channels are read here (never ``/truth/...``)."""

from __future__ import annotations

import json
from bisect import bisect_right
from pathlib import Path

from behaviours import keys

READ_TOPICS = ("/tree/structure", "/tree", "/blackboard", "/events", "/recoveries", "/cmd_vel", "/arm", "/transcript")
INPUT_TOPICS = ("/meta", "/odom", "/scan/exact", "/scan", "/heard", "/inputs")  # what a rerun reads besides
#: the scans as JSON records with their exact ranges: ``/scan/exact`` (``/scan`` in recordings made
#: before ``/scan`` became a ROS 2 LaserScan in CDR); read into ``messages["/scan"]``
SCAN_TOPICS = ("/scan/exact", "/scan")


class RecordingError(ValueError):
    """The file is not a readable flight recording (one line, naming the file)."""


class Recording:
    """Everything robot-side in one recording, by tick.

    Attributes:
        nodes: the tree's nodes (id, name, type, parent, children), id = index.
        ticks: the ``/tree`` messages, one per tick (tick, time, ticked [[id, status, message]], changed).
        writes: per tick, the blackboard writes made in it ({key, writer, value | same}).
        messages: per robot-side topic, its messages in order.
    """

    def __init__(self, path: str | Path, *, inputs: bool = False, extra: tuple[str, ...] = ()):
        """``extra``: other topics to read into ``messages`` too (``/pose``, ``/map``, ...)."""
        from mcap.reader import make_reader

        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingError(f"{self.path}: no such file")
        topics = READ_TOPICS + (INPUT_TOPICS if inputs else ())
        topics += tuple(t for t in extra if t not in topics)
        self.messages: dict[str, list[dict]] = {t: [] for t in topics}
        try:
            with open(self.path, "rb") as f:
                for _schema, channel, message in make_reader(f).iter_messages(topics=list(topics)):
                    if channel.message_encoding == "json":  # (not the CDR channels: /scan)
                        self.messages[channel.topic].append(json.loads(message.data))
        except Exception as exc:  # noqa: BLE001 - whatever a damaged or foreign file raises: one line
            raise RecordingError(f"{self.path}: not a flight recording (MCAP): {type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'}") from None
        if inputs:
            self.messages["/scan"] = self.messages.pop("/scan/exact") or self.messages["/scan"]
        if not self.messages["/tree/structure"] or not self.messages["/tree"]:
            raise RecordingError(f"{self.path}: not a flight recording: no /tree channel")
        if inputs and not self.messages["/meta"]:
            raise RecordingError(f"{self.path}: the recording has no robot-side inputs (/meta): it cannot be rerun")
        self.meta = self.messages["/meta"][0] if self.messages.get("/meta") else None
        self.nodes = self.messages["/tree/structure"][0]["nodes"]
        self.ticks = self.messages["/tree"]
        self.times = [m["time"] for m in self.ticks]
        self.writes: list[list[dict]] = [[] for _ in self.ticks]
        for m in self.messages["/blackboard"]:
            if 0 <= m["tick"] < len(self.writes):
                self.writes[m["tick"]] += m["writes"]

    # ------------------------------------------------------------------ lookups
    def tick_at(self, t: float) -> int:
        """The last tick at or before simulated time ``t`` (the first one if ``t`` is earlier)."""
        return max(0, bisect_right(self.times, t) - 1)

    def statuses_at(self, tick: int) -> dict[int, tuple[str, str, int]]:
        """Each node's last status and message at ``tick``, with the tick it was last ticked in
        (nodes ticked in ``tick`` itself carry that tick)."""
        out: dict[int, tuple[str, str, int]] = {}
        for m in self.ticks[:tick + 1]:
            for i, status, message in m["ticked"]:
                out[i] = (status, message, m["tick"])
        return out

    def blackboard_at(self, tick: int) -> dict:
        """The blackboard's values after ``tick`` (from its writes; values written before the
        recording started are not known)."""
        values: dict = {}
        for ws in self.writes[:tick + 1]:
            for w in ws:
                if not w.get("same"):
                    values[w["key"]] = w.get("value")
        return values

    def events_until(self, t: float) -> list[tuple[float, str]]:
        return [(_time(m), m["message"]) for m in self.messages["/events"] if _time(m) <= t + 1e-9]

    def first_values(self, key: str) -> list[tuple[float, object]]:
        """Each change of ``key`` as (time, value)."""
        out = []
        for ws, m in zip(self.writes, self.ticks):
            for w in ws:
                if w["key"] == key and not w.get("same"):
                    out.append((m["time"], w.get("value")))
        return out

    def outcome(self):
        """(time, [kind, reason], writer) of the story's outcome, or None."""
        for ws, m in zip(self.writes, self.ticks):
            for w in ws:
                if w["key"] == keys.OUTCOME and not w.get("same") and w.get("value"):
                    return m["time"], w["value"], w["writer"]
        return None


def _time(m: dict) -> float:
    ts = m["timestamp"]
    return ts["sec"] + ts["nsec"] * 1e-9
