"""A flight recording's messages turned into the web view's data.

``ViewBuilder.add(topic, message)`` takes the recorder's messages in the order they were written
(a recording read in file order, or the live recorder's stream) and ``chunk()`` hands out what
was added since the last call, as one JSON-ready dict. The page appends chunks as they come, so a
recording read back is one chunk and a live run many, in the same format.

A chunk (every field optional; tick-keyed lists are sorted by tick):

- ``nodes``: the tree, ``[name, type, parent, [children]]`` by node id (``/tree/structure``);
- ``map``: the static map (``/map``): ``w``, ``h`` cells, ``res`` m, origin ``ox``, ``oy``, ``cells``
  (``pack``ed uint8, 0 free, 50 unknown, 100 occupied; row 0 at ``oy``, as Foxglove's Grid);
- ``meta``: seed, time budget, tick length (``/meta``); ``truth_objects``: ``[kind, x, y, label]``;
- ``s``: strings appended to the string table (node messages, blackboard keys and writers);
  ``v``: blackboard values appended to the value table (compact JSON text, floats rounded);
- ``k0``, ``t``: the first tick of the chunk and each tick's simulated time;
- ``tree``: per tick, ``0`` (nothing changed) or ``[changes, came, gone]``: ``changes`` flat
  ``[id, status, string, ...]`` for the nodes whose status or message differs from the one they
  were last ticked with (status 1 INVALID, 2 RUNNING, 3 SUCCESS, 4 FAILURE), ``came`` the nodes
  ticked in this tick and not in the one before, ``gone`` the reverse: enough for the page to
  rebuild ``Recording.statuses_at`` at any tick;
- ``bb``: ``[tick, [[key, writer, value or -1 when the value written is the same], ...]]``;
- ``pose``, ``truth``: ``[tick, x, y, yaw]`` (the estimate each tick it changed; the true pose,
  only where ``/truth/pose`` was recorded); ``cmd``: ``[tick, v, omega]``;
- ``scan_info`` (once): ``n`` rays from ``a0`` by ``da`` rad, the laser's ``mount`` in the base
  frame; ``scan``: the ``ticks`` of the chunk's scans and ``z`` their ranges (``pack``ed uint16
  centimetres, 0 nothing to draw: no return, or closer than range_min; ``n`` per scan, each ray
  stored as its difference from the ray before, modulo 2**16: a quarter smaller once compressed);
- ``plans``: ``[tick, node, name, [goal x, y, yaw], [x0, y0, x1, y1, ...]]``;
- ``objects``: ``[tick, [[kind, x, y, label, confirmed 0/1, id], ...]]`` each time the tracked
  objects (confirmed and unconfirmed) drawn differently;
- ``events``: ``[time, text]``; ``transcript``: ``[time, who, text]``; ``recoveries``:
  ``[time, kind, trigger]``; ``faults``: ``[time, text]``.

Floats are rounded (positions to the millimetre, plans and objects to the centimetre, values to
``VALUE_DIGITS``); ``pack`` is zlib (the page inflates it with the browser's own
``DecompressionStream``) then base64.
"""

from __future__ import annotations

import base64
import json
import math
import zlib

import numpy as np

STATUS_CODES = {"INVALID": 1, "RUNNING": 2, "SUCCESS": 3, "FAILURE": 4}
OBJECT_KEYS = ("/world/faces", "/world/rings", "/world/cylinders", "/world/coins", "/world/sightings")
VALUE_DIGITS = 3
VALUE_LIMIT = 20_000  # characters of one blackboard value kept (longer ones are cut, saying so)

#: what the view reads (never the rerun's inputs: /odom, /inputs, /detections, /tf are not needed)
VIEW_TOPICS = ("/meta", "/tree/structure", "/tree", "/blackboard", "/events", "/transcript", "/recoveries",
               "/faults", "/cmd_vel", "/pose", "/plan", "/scan/exact", "/scan", "/map", "/truth/pose",
               "/truth/objects")  # (/scan: the JSON scans of older recordings; now /scan/exact, /scan is CDR)


def pack(a: np.ndarray) -> str:
    """Little-endian bytes of ``a``, zlib-compressed, base64."""
    return base64.b64encode(zlib.compress(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes(), 9)).decode()


def rounded(v, digits: int = VALUE_DIGITS):
    """A JSON value with its floats rounded."""
    if isinstance(v, float):
        return round(v, digits) if math.isfinite(v) else str(v)
    if isinstance(v, dict):
        return {k: rounded(x, digits) for k, x in v.items()}
    if isinstance(v, list):
        return [rounded(x, digits) for x in v]
    return v


def _time(m: dict) -> float:
    ts = m["timestamp"]
    return ts["sec"] + ts["nsec"] * 1e-9


def _yaw(q: dict) -> float:
    return 2.0 * math.atan2(q.get("z", 0.0), q.get("w", 1.0))


def _xyyaw(pose: dict) -> list[float]:
    p = pose["position"]
    return [round(p["x"], 3), round(p["y"], 3), round(math.atan2(math.sin(_yaw(pose["orientation"])),
                                                                 math.cos(_yaw(pose["orientation"]))), 3)]


class ViewBuilder:
    """The view's data, message by message (see the module's docstring for the chunk format)."""

    def __init__(self):
        self._strings: dict[str, int] = {}
        self._values: dict[str, int] = {}
        self._tick = 0  # the tick the messages without a tick field belong to (the last /tree seen)
        self._ticks = 0  # /tree messages seen
        self._ticked_before: set[int] = set()
        self._objects: dict[str, list] = {}
        self._last_objects = None
        self._scan_n = None
        self.times: list[float] = []  # every tick's time so far (the test and the server read it)
        self._new()

    def _new(self) -> None:
        self._c: dict = {"s": [], "v": [], "k0": self._ticks, "t": [], "tree": [], "bb": [], "pose": [],
                         "truth": [], "cmd": [], "plans": [], "objects": [], "events": [], "transcript": [],
                         "recoveries": [], "faults": []}
        self._scans: list[np.ndarray] = []
        self._scan_ticks: list[int] = []

    def _s(self, text: str) -> int:
        i = self._strings.get(text)
        if i is None:
            i = self._strings[text] = len(self._strings)
            self._c["s"].append(text)
        return i

    def _v(self, value) -> int:
        text = json.dumps(rounded(value), separators=(",", ":"), ensure_ascii=False)
        if len(text) > VALUE_LIMIT:
            text = text[:VALUE_LIMIT] + f" ... ({len(text):,} characters in all)"
        i = self._values.get(text)
        if i is None:
            i = self._values[text] = len(self._values)
            self._c["v"].append(text)
        return i

    # ------------------------------------------------------------------ messages
    def add(self, topic: str, m: dict) -> None:
        """One message of ``topic`` (as the recorder wrote it)."""
        handler = getattr(self, "_on_" + topic.strip("/").replace("/", "_"), None)
        if handler is not None:
            handler(m)

    def _on_tree_structure(self, m: dict) -> None:
        self._c["nodes"] = [[n["name"], n["type"], n["parent"], n["children"]] for n in m["nodes"]]

    def _on_meta(self, m: dict) -> None:
        self._c["meta"] = {k: rounded(m[k]) for k in ("seed", "time_budget", "tick_s", "initial_guess") if k in m}

    def _on_map(self, m: dict) -> None:
        cells = np.frombuffer(base64.b64decode(m["data"]), dtype=np.uint8)
        w = int(m["column_count"])
        p = m["pose"]["position"]
        self._c["map"] = {"w": w, "h": len(cells) // w, "res": m["cell_size"]["x"], "ox": p["x"], "oy": p["y"],
                          "cells": pack(cells)}

    def _on_truth_objects(self, m: dict) -> None:
        out = []
        for e in m["entities"]:
            kind = next((d["value"] for d in e.get("metadata", []) if d["key"] == "kind"), "object")
            prims = e.get("spheres") or e.get("cylinders") or e.get("cubes") or []
            if not prims:
                continue
            p = prims[0]["pose"]["position"]
            label = e["texts"][0]["text"] if e.get("texts") else kind
            out.append([kind, round(p["x"], 2), round(p["y"], 2), label])
        self._c["truth_objects"] = out

    def _on_tree(self, m: dict) -> None:
        tick = int(m["tick"])
        self._tick = tick
        self._ticks += 1
        self.times.append(m["time"])
        self._c["t"].append(round(m["time"], 4))
        ticked = {i: (s, msg) for i, s, msg in m["ticked"]}
        changes = []
        for i in m["changed"]:
            if i in ticked:
                s, msg = ticked[i]
                changes += [i, STATUS_CODES.get(s, 0), self._s(msg)]
        now = set(ticked)
        came, gone = sorted(now - self._ticked_before), sorted(self._ticked_before - now)
        self._ticked_before = now
        self._c["tree"].append([changes, came, gone] if changes or came or gone else 0)

    def skip(self, time: float) -> None:
        """A tick whose messages did not reach the builder (the live view dropped them): its time,
        and nothing changed in it."""
        self._ticks += 1
        self.times.append(time)
        self._c["t"].append(round(time, 4))
        self._c["tree"].append(0)

    def _on_blackboard(self, m: dict) -> None:
        tick = int(m.get("tick", self._tick))
        out, objects = [], False
        for w in m["writes"]:
            if w.get("same"):
                out.append([self._s(w["key"]), self._s(w["writer"]), -1])
                continue
            out.append([self._s(w["key"]), self._s(w["writer"]), self._v(w.get("value"))])
            if w["key"] in OBJECT_KEYS:
                self._objects[w["key"]] = w.get("value") or []
                objects = True
        if out:
            self._c["bb"].append([tick, out])
        if objects:
            snap = []
            for key in OBJECT_KEYS:
                for o in self._objects.get(key) or ():
                    if not isinstance(o, dict) or not o.get("position"):
                        continue
                    kind = o.get("type") or key.rsplit("/", 1)[-1].rstrip("s")
                    label = o.get("identity") or o.get("colour") or ""
                    x, y = o["position"][0], o["position"][1]
                    snap.append([kind, round(x, 2), round(y, 2), f"{kind} {label}".strip(),
                                 1 if o.get("confirmed", key != "/world/sightings") else 0, o.get("id")])
            if snap != self._last_objects:
                self._last_objects = snap
                self._c["objects"].append([tick, snap])

    def _on_pose(self, m: dict) -> None:
        self._c["pose"].append([self._tick, *_xyyaw(m["pose"])])

    def _on_truth_pose(self, m: dict) -> None:
        self._c["truth"].append([self._tick, *_xyyaw(m["pose"])])

    def _on_cmd_vel(self, m: dict) -> None:
        self._c["cmd"].append([int(m.get("tick", self._tick)), round(m["v"], 3), round(m["omega"], 3)])

    def _on_plan(self, m: dict) -> None:
        xy = [round(c, 2) for p in m["poses"] for c in p[:2]]
        self._c["plans"].append([int(m.get("tick", self._tick)), m.get("node"), m.get("name", ""),
                                 rounded(list(m.get("goal") or []), 2), xy])

    def _on_scan_exact(self, m: dict) -> None:
        self._on_scan(m)

    def _on_scan(self, m: dict) -> None:
        r = np.asarray(m["ranges"], dtype=float)
        exact = m.get("exact") or {}
        range_max = exact.get("range_max") if isinstance(exact, dict) else None
        if self._scan_n is None:
            self._scan_n = len(r)
            n = max(1, len(r) - 1)
            mount = m.get("pose", {}).get("position", {})
            self._c["scan_info"] = {"n": len(r), "a0": m["start_angle"], "da": (m["end_angle"] - m["start_angle"]) / n,
                                    "mount": [mount.get("x", 0.0), mount.get("y", 0.0)]}
        if len(r) != self._scan_n:  # (never in this robot's recordings) padded or cut to the first scan's rays
            r = np.resize(r, self._scan_n)
        miss = ~np.isfinite(r) | (r <= 0)
        if isinstance(range_max, (int, float)):
            miss |= r > float(range_max) + 1e-6
        cm = np.where(miss, 0, np.clip(np.round(r * 100.0), 1, 65535)).astype(np.uint16)
        self._scans.append(np.diff(cm, prepend=np.uint16(0)))  # (uint16: modulo 2**16, undone by a running sum)
        self._scan_ticks.append(int(m.get("tick", self._tick)))

    def _on_events(self, m: dict) -> None:
        self._c["events"].append([round(_time(m), 3), m["message"]])

    def _on_transcript(self, m: dict) -> None:
        self._c["transcript"].append([round(_time(m), 3), m.get("name", ""), m["message"]])

    def _on_recoveries(self, m: dict) -> None:
        self._c["recoveries"].append([round(m["time"], 3), m.get("kind", ""), m.get("trigger", "")])

    def _on_faults(self, m: dict) -> None:
        if "spec" in m:
            if m["spec"] not in ("none", ""):
                self._c["faults"].append([round(m["time"], 3), f"fault spec: {m['spec']}"])
        else:
            self._c["faults"].append([round(m.get("at", m["time"]), 3), f"{m.get('fault', '')}: {m.get('detail', '')}"])

    # ------------------------------------------------------------------ out
    def chunk(self) -> dict:
        """What was added since the last call (empty lists left out)."""
        c = self._c
        if self._scans:
            c["scan"] = {"ticks": self._scan_ticks, "z": pack(np.concatenate(self._scans))}
        out = {k: v for k, v in c.items() if v != [] or k == "t"}
        self._new()
        return out


def build(path, *, topics=VIEW_TOPICS) -> tuple[dict, ViewBuilder]:
    """A recording read back in the order it was written: its data as one chunk.

    Raises ``mission.flight.reading.RecordingError`` (one line naming the file) for a missing
    file, a file that is not MCAP or a recording without a tree."""
    from pathlib import Path

    from mcap.reader import make_reader

    from mission.flight.reading import RecordingError

    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    b = ViewBuilder()
    try:
        with open(path, "rb") as f:
            for _schema, channel, message in make_reader(f).iter_messages(topics=list(topics), log_time_order=False):
                if channel.message_encoding == "json":  # (not the CDR channels: /scan)
                    b.add(channel.topic, json.loads(message.data))
    except Exception as exc:  # noqa: BLE001 - whatever a damaged or foreign file raises: one line
        raise RecordingError(f"{path}: not a flight recording (MCAP): {type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'}") from None
    chunk = b.chunk()
    if "nodes" not in chunk or not b.times:
        raise RecordingError(f"{path}: not a flight recording: no /tree channel")
    return chunk, b
