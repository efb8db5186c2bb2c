"""The web view in a real browser (headless Chromium from the system's packages, driven by
Selenium; skipped without them): the page of a default-world recording at three moments against
the recording (each node's status, the robot where it is drawn, the last event shown), the keys,
a click on an event, the tooltip, a collapsed subtree; ``mission run --serve``: live updates in the
page while the mission runs, the slider looking back, the server on 127.0.0.1 only."""

from __future__ import annotations

import base64
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mission.flight.reading import Recording

REPO = Path(__file__).resolve().parents[2]
ROBOT_RGB = (31, 111, 235)  # view.js: the estimate's disc, #1f6feb


def wait_for(browser, script: str, timeout: float = 30.0, what: str = ""):
    end = time.monotonic() + timeout
    while True:
        value = browser.execute_script(script)
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what or script}")
        time.sleep(0.05)


def open_page(browser, url: str) -> None:
    browser.get(url)
    wait_for(browser, "return window.view && (window.view.ready || window.view.error)", what="the page")
    assert browser.execute_script("return window.view.error || null") is None
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors


def set_slider(browser, tick: int) -> None:
    browser.execute_script("const s = document.getElementById('slider'); s.value = arguments[0];"
                           "s.dispatchEvent(new Event('input', {bubbles: true}));", tick)


SHOWN = """return {
  tick: Number(document.getElementById('slider').value),
  rows: [...document.querySelectorAll('#tree .row')].map(r => [Number(r.dataset.id), r.dataset.status,
        r.classList.contains('stale'), r.classList.contains('path'), r.querySelector('.msg').textContent]),
  est: (e => e ? [Number(e.dataset.x), Number(e.dataset.y)] : null)(document.getElementById('est')),
  robot: window.view.robot,
  event: (li => li ? [li.querySelector('.t').textContent, li.querySelector('.x').textContent] : null)(
        document.querySelector('#events li.ev.current')),
  width: document.getElementById('map').width,
};"""


def pixel(browser, x: float, y: float) -> list[int]:
    return browser.execute_script("return [...document.getElementById('map').getContext('2d')"
                                  ".getImageData(arguments[0], arguments[1], 1, 1).data];", round(x), round(y))


@pytest.fixture(scope="module")
def recording(short_default_report):
    return Recording(short_default_report / "flight.mcap", extra=("/map",))


def test_the_page_at_three_moments_matches_the_recording(browser, short_default_report, recording, tmp_path):
    rec = recording
    open_page(browser, (short_default_report / "view.html").as_uri())
    grid = rec.messages["/map"][0]
    w, res = grid["column_count"], grid["cell_size"]["x"]
    h = len(base64.b64decode(grid["data"])) // w
    ox, oy = grid["pose"]["position"]["x"], grid["pose"]["position"]["y"]
    events = rec.events_until(rec.times[-1])
    assert len(events) >= 3
    moments = (5.0, events[2][0] + 1.0, rec.times[-1])  # before any event, after the third, the end
    for n, t in enumerate(moments):
        tick = rec.tick_at(t + 1e-6)
        set_slider(browser, tick)
        shown = browser.execute_script(SHOWN)
        assert shown["tick"] == tick
        # the tree: every node's status as last ticked (faded when not ticked in this tick), the running path
        want = rec.statuses_at(tick)
        ticked = {i: s for i, s, _m in rec.ticks[tick]["ticked"]}
        assert len(shown["rows"]) == len(rec.nodes)
        for i, status, stale, path, msg in shown["rows"]:
            st, message, last = want.get(i, ("none", "", -1))
            assert (status, msg, stale) == (st, message, last != tick), (t, rec.nodes[i]["name"])
            assert path == (ticked.get(i) == "RUNNING"), (t, rec.nodes[i]["name"])
        if n < 2:  # (at the end the root has ended)
            assert shown["rows"][0][3], "the root runs: the running path starts there"
        # the robot: drawn where the recording's estimate is
        x, y, _yaw = rec.blackboard_at(tick)["/robot/pose"]
        assert shown["est"] == pytest.approx([x, y], abs=6e-4)
        scale = shown["width"] / (w * res)
        u, v = (x - ox) * scale, (oy + h * res - y) * scale
        assert (shown["robot"]["px"], shown["robot"]["py"]) == pytest.approx((u, v), abs=1.0)
        assert pixel(browser, u, v)[:3] == pytest.approx(ROBOT_RGB, abs=4), "the robot's disc is drawn there"
        # the last event shown is the recording's last event by then
        last = [e for e in events if e[0] <= rec.times[tick] + 1e-6]
        if last:
            assert shown["event"] == [f"{last[-1][0]:.1f} s", last[-1][1]]
        else:
            assert shown["event"] is None
        browser.save_screenshot(str(tmp_path / f"moment-{n}.png"))


def test_keys_step_and_play_a_click_on_an_event_moves_the_slider(browser, short_default_report, recording):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    rec = recording
    open_page(browser, (short_default_report / "view.html").as_uri())
    set_slider(browser, 100)
    browser.execute_script("document.activeElement && document.activeElement.blur()")
    keys = ActionChains(browser)
    tick = lambda: browser.execute_script("return window.view.tick")  # noqa: E731
    keys.send_keys(Keys.ARROW_RIGHT).perform()
    assert tick() == 101
    keys.send_keys(Keys.ARROW_RIGHT).perform()
    ActionChains(browser).send_keys(Keys.ARROW_LEFT).perform()
    assert tick() == 102 - 1
    ActionChains(browser).send_keys(Keys.SPACE).perform()
    assert browser.execute_script("return window.view.playing()")
    wait_for(browser, "return window.view.tick > 110", timeout=10, what="playing")
    ActionChains(browser).send_keys(Keys.SPACE).perform()
    assert not browser.execute_script("return window.view.playing()")
    stopped = tick()
    time.sleep(0.3)
    assert tick() == stopped
    # with the slider or the play button focused: still one tick a key, one toggle a space
    browser.find_element(By.ID, "slider").click()
    set_slider(browser, 200)
    ActionChains(browser).send_keys(Keys.ARROW_RIGHT).perform()
    assert tick() == 201
    browser.find_element(By.ID, "play").click()
    assert browser.execute_script("return window.view.playing()")
    ActionChains(browser).send_keys(Keys.SPACE).perform()
    time.sleep(0.2)
    assert not browser.execute_script("return window.view.playing()")
    # a click on an event: the slider goes to its time, and it is the last event shown
    t, text = rec.events_until(rec.times[-1])[2]
    item = browser.find_elements(By.CSS_SELECTOR, "#events li.ev")[2]
    assert item.find_element(By.CSS_SELECTOR, ".x").text == text
    item.click()
    want = rec.tick_at(t + 1e-6)
    assert browser.execute_script("return Number(document.getElementById('slider').value)") == want == tick()
    assert "current" in item.get_attribute("class")
    # the feedback message on hover; a collapsed subtree
    budget = next(n["id"] for n in rec.nodes if n["name"] == "Time budget")
    row = browser.find_element(By.CSS_SELECTOR, f'#tree .row[data-id="{budget}"]')
    ActionChains(browser).move_to_element(row).perform()
    tip = browser.find_element(By.ID, "tip")
    assert tip.is_displayed() and rec.statuses_at(want)[budget][1] in tip.text
    parent = rec.nodes[budget]["parent"]
    browser.find_element(By.CSS_SELECTOR, f'#tree li[data-id="{parent}"] > .row > .tog').click()
    assert not row.is_displayed()
    browser.find_element(By.ID, "expand").click()
    assert row.is_displayed()


# ---------------------------------------------------------------------------------- --serve


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _other_addresses() -> set[str]:
    """This machine's IPv4 addresses other than loopback (as far as it can tell without a network)."""
    out = set()
    try:
        out |= {a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
    except OSError:
        pass
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # (a UDP connect sends nothing)
        try:
            s.connect(("10.255.255.255", 1))
            out.add(s.getsockname()[0])
        except OSError:
            pass
    return {a for a in out if not a.startswith("127.") and a != "0.0.0.0"}


def _listening(port: int) -> list[str]:
    """The local addresses listening on ``port`` (/proc/net/tcp and tcp6, hex as the kernel writes them)."""
    found = []
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            addr, hexport = f[1].rsplit(":", 1)
            if int(hexport, 16) == port and f[3] == "0A":  # LISTEN
                found.append(addr)
    return found


def test_serve_updates_the_page_live_on_127_0_0_1_only(browser, short_default_world):
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "mission", "run", "--world", str(short_default_world), "--serve",
                             "--port", str(port), "--quiet", "--no-record"], stderr=subprocess.PIPE, text=True, env=env)
    lines: list[str] = []
    started = threading.Event()

    def read_stderr():
        for line in proc.stderr:
            lines.append(line)
            if "web view at" in line:
                started.set()

    threading.Thread(target=read_stderr, daemon=True).start()
    try:
        assert started.wait(120), "".join(lines)
        url = f"http://127.0.0.1:{port}/"
        assert url in "".join(lines)
        # bound to 127.0.0.1 only: the kernel's table, and a connection to another address refused
        if Path("/proc/net/tcp").exists():
            assert _listening(port) == ["0100007F"], _listening(port)
        for addr in _other_addresses():
            with pytest.raises(OSError):
                socket.create_connection((addr, port), timeout=3).close()
        open_page(browser, url)
        # at least three live updates, each with more ticks
        seen = []
        end = time.monotonic() + 180
        while len(seen) < 3 and time.monotonic() < end:
            n = browser.execute_script("return window.view.times().length")
            if n and (not seen or n > seen[-1]):
                seen.append(n)
            time.sleep(0.2)
        assert len(seen) >= 3 and browser.execute_script("return window.view.updates") >= 3, seen
        tick, n = browser.execute_script("return [window.view.tick, window.view.times().length]")
        assert tick == n - 1, "the page follows the run"
        # the slider looks back while the run goes on
        set_slider(browser, 0)
        assert not browser.execute_script("return document.getElementById('follow').checked")
        before = browser.execute_script("return window.view.times().length")
        wait_for(browser, f"return window.view.times().length > {before} || window.view.ended", timeout=60,
                 what="another update")
        assert browser.execute_script("return window.view.tick") == 0
        assert browser.execute_script("return document.querySelector('#tree .row').dataset.status") != "none"
        assert proc.wait(timeout=600) in (0, 1), "".join(lines)
        wait_for(browser, "return window.view.ended", timeout=30, what="the end event")
        assert browser.execute_script("return Number(document.getElementById('slider').max)") > seen[-1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    with pytest.raises(OSError):  # the server went with the mission
        socket.create_connection(("127.0.0.1", port), timeout=3).close()


def test_without_a_recorded_map_the_scans_draw_the_walls(browser, short_default_report, recording, tmp_path):
    from mission.web.data import build
    from mission.web.page import render

    chunk, _ = build(short_default_report / "flight.mcap")
    del chunk["map"]
    page = tmp_path / "no-map.html"
    page.write_text(render([chunk], title="no map"))
    open_page(browser, page.as_uri())
    tick = len(recording.ticks) - 1
    set_slider(browser, tick)
    shown = browser.execute_script(SHOWN)
    x, y, _yaw = recording.blackboard_at(tick)["/robot/pose"]
    assert shown["est"] == pytest.approx([x, y], abs=6e-4)
    u, v = browser.execute_script("return window.view.worldToPx(arguments[0], arguments[1])", x, y)
    assert pixel(browser, u, v)[:3] == pytest.approx(ROBOT_RGB, abs=4)
    grey = browser.execute_script(
        "const c = document.getElementById('map'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        "let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] < 200 && d[i] === d[i + 1] && d[i] === d[i + 2]) n++;"
        "return n;")
    assert grey > 500, "the walls, from the scans"
    browser.save_screenshot(str(tmp_path / "no-map.png"))
