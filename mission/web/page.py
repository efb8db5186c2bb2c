"""The web view's HTML: one file with its style, script and data inlined (nothing fetched)."""

from __future__ import annotations

import html
import json
import re
from importlib import resources
from pathlib import Path


def _asset(name: str) -> str:
    return resources.files("mission.web").joinpath("assets", name).read_text(encoding="utf-8")


def _script_json(value) -> str:
    """JSON to put inside a ``<script type="application/json">`` element: every ``<`` escaped, so
    no text of the recording can close the element."""
    return json.dumps(value, separators=(",", ":"), ensure_ascii=False).replace("<", "\\u003c")


def render(chunks: list[dict] | None, *, title: str, live: bool = False) -> str:
    """The page: ``chunks`` inlined (``mission.web.data``), or none and ``live``: the page then
    reads its chunks from the server's ``stream`` (server-sent events)."""
    data = "null" if chunks is None else _script_json({"title": title, "chunks": chunks})
    script = ("window.VIEW_LIVE = true;\n" if live else "") + _asset("view.js")
    parts = {"TITLE": html.escape(title), "STYLE": _asset("view.css"),
             "SCRIPT": script.replace("</script", "<\\/script"), "DATA": data}
    # one pass: a title or a recording's text that happens to read __DATA__ is not replaced again
    return re.sub(r"__(TITLE|STYLE|SCRIPT|DATA)__", lambda m: parts[m.group(1)], _asset("view.html"))


def write_view(recording: str | Path, out: str | Path, *, title: str | None = None) -> dict:
    """The page of a recording, written to ``out``; returns its figures (bytes, ticks, seconds of
    simulated time). Raises ``mission.flight.reading.RecordingError`` for a file that is not a
    flight recording."""
    from mission.web.data import build

    recording, out = Path(recording), Path(out)
    chunk, builder = build(recording)
    title = title or f"{recording.name}: mission view"
    text = render([chunk], title=title)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    return {"file": str(out), "bytes": out.stat().st_size, "ticks": len(builder.times),
            "sim_time_s": round(builder.times[-1], 3) if builder.times else 0.0}
