"""The web view without a browser: its data rebuild every tick's statuses as the recording has
them, the page is one self-contained file, bad input is one line, the live server streams a
mission's chunks and binds 127.0.0.1 only, a bad --port is one line. (tests/mission/test_web_browser.py
opens the page in headless Chromium.)"""

from __future__ import annotations

import json
import re
import socket
import threading
import urllib.request

import pytest
from mcap.reader import make_reader

from mission.cli import main
from mission.flight.reading import Recording
from mission.web.data import STATUS_CODES, VIEW_TOPICS, build
from mission.web.live import LiveView
from mission.web.page import render

NAMES = {v: k for k, v in STATUS_CODES.items()}


def replay(chunk: dict, tick: int) -> dict[int, tuple[str, str, int]]:
    """What the page does with ``tree`` (view.js applyTick), in Python: each node's status,
    message and last tick at ``tick``."""
    status, msg, ticked, last = {}, {}, set(), {}
    for k, d in enumerate(chunk["tree"][:tick + 1]):
        if not d:
            continue
        changes, came, gone = d
        for i in range(0, len(changes), 3):
            status[changes[i]], msg[changes[i]] = NAMES[changes[i + 1]], chunk["s"][changes[i + 2]]
        ticked |= set(came)
        for i in gone:
            ticked.discard(i)
            last[i] = k - 1
    return {i: (status[i], msg[i], tick if i in ticked else last[i]) for i in status}


def test_the_data_rebuild_every_ticks_statuses_and_the_blackboard(short_default_report):
    path = short_default_report / "flight.mcap"
    rec = Recording(path)
    chunk, builder = build(path)
    assert len(chunk["t"]) == len(rec.ticks) and builder.times == rec.times
    for tick in range(0, len(rec.ticks), 7):
        assert replay(chunk, tick) == rec.statuses_at(tick), tick
    last = len(rec.ticks) - 1
    assert replay(chunk, last) == rec.statuses_at(last)
    # the blackboard: the last value written to each key, floats rounded
    keys = {}
    for tick, writes in chunk["bb"]:
        for key, _writer, val in writes:
            if val >= 0:
                keys[chunk["s"][key]] = json.loads(chunk["v"][val])
    want = rec.blackboard_at(last)
    assert set(keys) == set(want)
    assert keys["/robot/pose"] == pytest.approx(want["/robot/pose"], abs=6e-4)
    assert [e[1] for e in chunk["events"]] == [e for _t, e in rec.events_until(rec.times[-1] + 1)]


def test_the_page_is_self_contained_and_small(short_default_report):
    text = (short_default_report / "view.html").read_text()
    assert len(text.encode()) < 20_000_000
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)\s*=\s*["'](?!data:)""", text, re.I), "nothing fetched"
    code = re.sub(r'<script id="view-data".*?</script>', "", text, flags=re.S)
    assert "http://" not in code and "https://" not in code
    # the data is in the page and is the recording's
    data = json.loads(re.search(r'<script id="view-data" type="application/json">(.*?)</script>', text, re.S).group(1))
    assert len(data["chunks"][0]["t"]) == len(Recording(short_default_report / "flight.mcap").ticks)


def test_a_recordings_text_cannot_close_the_script_element():
    page = render([{"s": ["</script><b>x</b>"], "t": [], "k0": 0}], title="</title>__DATA__")
    assert page.count("</script>") == 2  # the data's and the code's own
    assert "&lt;/title&gt;__DATA__" in page


@pytest.mark.parametrize("content", [None, b"not an mcap file at all", b""])
def test_view_of_a_missing_or_foreign_file_is_one_line_exit_2(tmp_path, capsys, content):
    f = tmp_path / "x.mcap"
    if content is not None:
        f.write_bytes(content)
    assert main(["view", str(f), "-o", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(f) in err and "Traceback" not in err
    assert not (tmp_path / "v.html").exists()


def test_view_writes_the_page_beside_the_recording(short_default_report, tmp_path, capsys):
    import shutil

    shutil.copy(short_default_report / "flight.mcap", tmp_path / "flight.mcap")
    assert main(["view", str(tmp_path / "flight.mcap")]) == 0
    assert (tmp_path / "view.html").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


def _messages(path):
    with open(path, "rb") as f:
        for _s, channel, m in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "json":  # (/scan is CDR; the recorder gives the view /scan/exact)
                yield channel.topic, json.loads(m.data)


def test_the_live_server_streams_chunks_then_ends(short_default_report):
    live = LiveView(0, interval=0.0)
    live.start()
    try:
        assert live._server.server_address[0] == "127.0.0.1"
        with urllib.request.urlopen(live.url, timeout=10) as r:
            assert b'id="view-data"' in r.read() and r.headers["Content-Type"].startswith("text/html")
        got: list[str] = []

        def read():
            with urllib.request.urlopen(live.url + "stream", timeout=30) as r:
                for line in r:
                    got.append(line.decode())
                    if line.startswith(b"event: end"):
                        return

        reader = threading.Thread(target=read)
        reader.start()
        ticks = 0
        for topic, msg in _messages(short_default_report / "flight.mcap"):
            if topic == "/tree" and ticks:
                live.tick_done()  # (the recorder says a tick is done after its messages)
            ticks += topic == "/tree"
            live.message(topic, msg)
            if ticks > 60:
                break
        live.tick_done()
        live.closed()
        reader.join(timeout=30)
    finally:
        live.stop()
    data = [json.loads(line[6:]) for line in got if line.startswith("data: {")]
    assert len(data) >= 3 and any(line.startswith("event: end") for line in got)
    assert sum(len(c["t"]) for c in data) == 61
    assert "nodes" in data[0] and all(c["k0"] == sum(len(d["t"]) for d in data[:i]) for i, c in enumerate(data))


@pytest.mark.parametrize("argv, expected", [
    (["--serve", "--port", "70000"], "--port 70000: expected a port number"),
    (["--serve", "--port", "-1"], "--port -1: expected a port number"),
    (["--serve", "--port", "eighty"], "--port: invalid int value"),
    (["--port", "8765"], "--port 8765: only with --serve"),
])
def test_a_bad_port_is_one_line_exit_2(capsys, argv, expected):
    with pytest.raises(SystemExit) as e:  # (argparse's own errors exit; the command's return 2)
        raise SystemExit(main(["run", "--world", "default", *argv]))
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and "Traceback" not in err


def test_a_port_in_use_is_one_line_exit_2(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["run", "--world", "default", "--serve", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--port {port}: cannot listen on 127.0.0.1:{port}" in err


def test_view_topics_are_recorded_channels():
    from mission.flight.recorder import CHANNELS

    assert set(VIEW_TOPICS) <= set(CHANNELS)
