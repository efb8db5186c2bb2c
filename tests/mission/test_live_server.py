"""``mission run --serve`` cannot be held by its clients (issue 27): clients that stop reading,
never ask, leave early or come late; the mission's end is followed, within 5 s, by the server
gone (no thread of it alive, the port free again); a full feeder queue drops (counted) instead of
blocking the mission.

The feed is the real recorder's (``FlightRecorder`` with the view as its listener, on a fake robot
with a small tree, a pose written each tick and a 2,000-ray scan of noisy ranges: socket buffers
fill as they would with a long real run), captured once and replayed into the real ``LiveView``
as the recorder calls it: ``message`` for each message, ``tick_done`` after each tick, ``closed``.
One real ``mission run --serve`` (a 5 s time budget) closes the file."""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import py_trees
import pytest
import yaml

from mission.web.data import VIEW_TOPICS
from mission.web.live import HOST, LiveLimits, LiveView
from mission.testing import FakeRobot, fresh_blackboard

REPO = Path(__file__).resolve().parents[2]
BOUND_S = 5.0  # the bound: the run is over within its mission's time plus 5 s
RUNS = 32
RAYS = 2000


# ---------------------------------------------------------------------------------- the feed
class _Capture:
    """A recorder listener that keeps each tick's view messages (the first tick's list has the
    messages written before the first tick too)."""

    def __init__(self):
        self.ticks: list[list[tuple[str, dict]]] = [[]]

    def message(self, topic, msg):
        if topic in VIEW_TOPICS:
            self.ticks[-1].append((topic, msg))

    def tick_done(self):
        self.ticks.append([])

    def closed(self):
        if not self.ticks[-1]:
            self.ticks.pop()


class _Walk(py_trees.behaviour.Behaviour):
    """Writes a pose each tick and says how far it has gone (a node whose message changes)."""

    def __init__(self, name, robot):
        super().__init__(name)
        self.robot, self.n = robot, 0
        self.bb = self.attach_blackboard_client(name)
        from behaviours import keys

        self.key = keys.POSE
        self.bb.register_key(key=keys.POSE, access=py_trees.common.Access.WRITE)

    def update(self):
        self.n += 1
        x, y, yaw = self.robot.pose
        self.bb.set(self.key, (round(x, 3), round(y, 3), round(yaw, 3)))
        self.feedback_message = f"{self.n * 0.1:.1f} s walked"
        return py_trees.common.Status.RUNNING


@pytest.fixture(scope="module")
def feed(tmp_path_factory):
    """600 ticks (60 s simulated) as the real recorder hands them to its listener."""
    from mission.flight.recorder import FlightRecorder
    from robot_api.messages import LaserScan

    fresh_blackboard()
    rng = np.random.default_rng(27)
    robot = FakeRobot()
    cap = _Capture()
    rec = FlightRecorder(tmp_path_factory.mktemp("live-feed") / "f.mcap", robot, listener=cap)
    root = py_trees.composites.Parallel("Mission", policy=py_trees.common.ParallelPolicy.SuccessOnAll(), children=[
        _Walk("Walk", robot), py_trees.behaviours.Running("Look")])
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(timeout=5.0)
    rec.start(tree, robot.static_map(), meta={"seed": 27, "time_budget": 60.0, "tick_s": 0.1})
    for k in range(600):
        rec.robot.cmd_vel(0.2, 0.3 * math.sin(k / 20))
        ranges = (2.0 + rng.normal(0.0, 0.3, RAYS)).astype(np.float32)
        rec.scan(LaserScan(robot.now(), -math.pi, 2 * math.pi / RAYS, ranges, 0.12, 8.0, mount_xy=(0.05, 0.0)))
        tree.tick()
        rec.tick(robot.now(), true_pose=robot.pose)
        robot.step(0.1)
    rec.close()
    fresh_blackboard()
    assert len(cap.ticks) == 600
    return cap.ticks


def play(live: LiveView, ticks, period: float) -> float:
    """The recorder's calls for ``ticks``, one tick every ``period`` s of wall time; returns the
    longest any call took (the mission's thread must never wait on the view)."""
    worst = 0.0
    for tick in ticks:
        t0 = time.perf_counter()
        for topic, msg in tick:
            live.message(topic, msg)
        live.tick_done()
        worst = max(worst, time.perf_counter() - t0)
        time.sleep(period)
    t0 = time.perf_counter()
    live.closed()
    return max(worst, time.perf_counter() - t0)


# ---------------------------------------------------------------------------------- the checks
def _socket_inodes() -> set[str]:
    out = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        m = re.fullmatch(r"socket:\[(\d+)\]", target)
        if m:
            out.add(m.group(1))
    return out


def port_held(port: int) -> list[str]:
    """This process's TCP sockets whose local port is ``port`` (the listening one, the clients'
    accepted ones), as ``state`` hex codes of /proc/net/tcp; [] when the server let go of it all."""
    mine, held = _socket_inodes(), []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        f = line.split()
        if int(f[1].split(":")[1], 16) == port and f[9] in mine:
            held.append(f[3])
    return held


def port_free(port: int) -> bool:
    """The port can be listened on again (as the next ``--serve --port P`` does: SO_REUSEADDR,
    as http.server sets it) and this process holds no socket on it."""
    if port_held(port):
        return False
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((HOST, port))
            s.listen()
        except OSError:
            return False
    return True


def connect(port: int, *, rcvbuf: int | None = None) -> socket.socket:
    s = socket.socket()
    if rcvbuf is not None:  # (small: the server's writes to a client that does not read fill up soon)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(10.0)
    s.connect((HOST, port))
    return s


def ask(s: socket.socket, path: str) -> None:
    s.sendall(f"GET {path} HTTP/1.1\r\nHost: {HOST}\r\n\r\n".encode())


def read_stream(s: socket.socket) -> bytes:
    """All of a stream, to its end event or its close."""
    got = b""
    while b"event: end" not in got:
        try:
            data = s.recv(1 << 16)
        except OSError:
            break
        if not data:
            break
        got += data
    return got


def gone(port: int, end: float) -> tuple[float, list[str], bool]:
    """When the server of ``port`` is over (no thread of it alive, the port free), looked at
    every 20 ms until ``BOUND_S`` + 1 s after ``end``; returns that time (or the last look), the
    threads still alive and whether the port is free."""
    while True:
        now = time.monotonic()
        threads = [t.name for t in threading.enumerate() if t.name.startswith(f"view-{port}-")]
        free = not threads and port_free(port)
        if free or now - end > BOUND_S + 1.0:
            return now, threads, free
        time.sleep(0.02)


# ---------------------------------------------------------------------------------- the race
def test_clients_that_never_read_or_never_ask_cannot_hold_the_end(feed):
    """The race of issue 27, deterministic: a client that asks for /stream and never reads (the
    server's write to it fills the socket's buffers and blocks) and one that connects and never
    sends its request (the server's read of the request line blocks); the old server had no
    timeout on either and closed neither at the end, so both threads and their sockets outlived
    the mission (daemons: Python 3.11 still exits; handler threads that are not daemons,
    socketserver's default, are joined by ``server_close()``, which would then hang for good).
    Beside them a client that reads it all gets every tick and the ``end`` event."""
    before = set(threading.enumerate())
    live = LiveView(0, interval=0.05)
    port = live.port
    live.start()
    silent = connect(port)  # never sends a request
    stalled = connect(port, rcvbuf=4096)
    ask(stalled, "/stream")  # never reads
    reader = connect(port)
    ask(reader, "/stream")
    got: list[bytes] = []
    t = threading.Thread(target=lambda: got.append(read_stream(reader)), name="test-reader")
    t.start()
    try:
        worst_call = play(live, feed * 3, 0.0005)  # (about 6 MB of stream: more than the sockets' buffers hold)
        end = time.monotonic()
        live.stop()
        stop_s = time.monotonic() - end
        over, _, _ = gone(port, end)
        delay = over - end
        t.join(timeout=10)
        left = [th for th in threading.enumerate() if th not in before]
        held = port_held(port)
    finally:
        for s in (silent, stalled, reader):
            s.close()
    print(f"stop took {stop_s:.2f} s (at most {live.limits.stop_bound:.1f} s), over {delay:.2f} s after the end; longest recorder call "
          f"{worst_call * 1e3:.1f} ms, dropped {live.dropped}")
    assert not left, f"threads left alive after stop(): {[th.name for th in left]}"
    assert not held, f"sockets still on port {port}: states {held}"
    assert port_free(port)
    assert delay <= BOUND_S and stop_s <= live.limits.stop_bound + 0.5
    assert worst_call < 2.0  # (they only append and put_nowait: the GIL's waits, never a client's 5 s timeout)
    text = got[0].decode()
    assert text.rstrip().endswith("event: end\ndata: {}")
    chunks = [json.loads(line[6:]) for line in text.splitlines() if line.startswith("data: {") and line != "data: {}"]
    assert sum(len(c["t"]) for c in chunks) == 3 * len(feed)  # (dropped ticks too: nothing changed in them)


def test_a_full_queue_drops_ticks_counted_and_the_view_keeps_their_place(feed):
    """The recorder's calls never wait: with the feeder behind (here: not started) and the queue
    full, a tick is dropped and counted; the view still has one entry per tick (a dropped tick is
    one where nothing changed), so the page's tick numbers stay the recording's."""
    live = LiveView(0, interval=0.0, limits=LiveLimits(queue_ticks=5))
    for tick in feed[:40]:  # (a put that waited would hang here: nothing reads the queue)
        for topic, msg in tick:
            live.message(topic, msg)
        live.tick_done()
    assert live.dropped["ticks"] == 35 and live.dropped["messages"] > 35
    live.start()
    live.closed()
    live.stop()
    chunks = [json.loads(c) for c in live.chunks]
    assert "nodes" in chunks[0] and "map" in chunks[0]  # (the first tick's messages came through)
    assert sum(len(c["t"]) for c in chunks) == 40
    assert [c["k0"] for c in chunks] == [sum(len(d["t"]) for d in chunks[:i]) for i in range(len(chunks))]
    assert not live.threads()


# ---------------------------------------------------------------------------------- the stress test
KINDS = ("page", "stream-part", "stream-all", "never-read", "never-ask", "late")


def _client(kind: str, port: int, rng: np.random.Generator, mission_s: float, ended: threading.Event,
            hold: threading.Event, out: dict) -> None:
    """One client of ``kind``; what happened goes to ``out[kind]`` (a count)."""
    try:
        if kind == "late":
            ended.wait(15)
            time.sleep(rng.uniform(0.0, 0.6))
        else:
            time.sleep(rng.uniform(0.0, 0.8 * mission_s))
        s = connect(port, rcvbuf=4096 if kind == "never-read" else None)
    except OSError:  # (refused: the server has already gone)
        out["refused"] = out.get("refused", 0) + 1
        return
    try:
        if kind == "never-ask":
            hold.wait(30)
            return
        path = "/" if kind == "page" or (kind == "late" and rng.random() < 0.5) else "/stream"
        ask(s, path)
        if kind == "never-read":
            hold.wait(30)
            return
        if kind == "stream-all" or kind == "late":
            if rng.random() < 0.5:
                time.sleep(rng.uniform(0.0, 1.5))  # stalls once, then reads to the end
            if b"event: end" in read_stream(s) or path == "/":
                out[kind + " (to the end)"] = out.get(kind + " (to the end)", 0) + 1
            return
        want, got = int(rng.integers(1, 200_000)), 0
        while got < want:  # reads part of it, stalls, leaves
            data = s.recv(min(1 << 14, want - got))
            if not data:
                break
            got += len(data)
            if rng.random() < 0.1:
                time.sleep(rng.uniform(0.0, 0.5))
        time.sleep(rng.uniform(0.0, 1.0))
    except OSError:
        pass
    finally:
        s.close()


def one_run(i: int, feed, seed: int) -> dict:
    """A short mission with the server: the feed (a random slice of 20 to 300 ticks played 1 to 3
    times, over about 0.8 to 2 s of wall time) and 3 to 7 random clients; returns its end delay and what was left."""
    rng = np.random.default_rng([seed, i])
    n = int(rng.integers(20, len(feed) // 2))
    start = int(rng.integers(0, len(feed) - n))
    # (the first tick carries the tree and the map; a slice played up to 3 times: up to about 3.5 MB
    # of stream, more than a socket's buffers hold for a client that does not read)
    ticks = feed[:1] + feed[start + 1:start + n] * int(rng.integers(1, 4))
    mission_s = float(rng.uniform(0.8, 2.0))
    period = mission_s / len(ticks)
    live = LiveView(0, interval=float(rng.uniform(0.05, 0.5)))
    port = live.port
    live.start()
    ended, hold, out = threading.Event(), threading.Event(), {}
    kinds = [KINDS[k] for k in rng.integers(0, len(KINDS), int(rng.integers(3, 8)))]
    clients = [threading.Thread(target=_client, name=f"test-{port}-{k}", daemon=True,
                                args=(k, port, np.random.default_rng([seed, i, j]), mission_s, ended, hold, out))
               for j, k in enumerate(kinds)]
    for c in clients:
        c.start()
    t0 = time.monotonic()
    worst_call = play(live, ticks, period)
    end = time.monotonic()
    ended.set()
    live.stop()
    stopped = time.monotonic()
    over, view_threads, free = gone(port, end)
    hold.set()
    for c in clients:
        c.join(timeout=20)
    return {"run": i, "port": port, "ticks": len(ticks), "mission_s": end - t0, "stop_s": stopped - end,
            "end_delay_s": over - end, "threads": view_threads, "free": free, "kinds": kinds, "out": out,
            "worst_call_s": worst_call, "dropped": dict(live.dropped), "clients_left": [c.name for c in clients if c.is_alive()]}


def test_serve_stress_clients_cannot_hold_the_end(feed, measured):
    """Issue 27's stress test: 32 short runs with the live server, 4 at a time, each with 3 to 7
    clients (seeded) that read part of the page or the stream, stall and leave at random moments,
    never read, never ask, or come after the mission has ended. Every run is over (no thread of
    its server alive, its port free again) within 5 s of its mission's end."""
    before = set(threading.enumerate())
    t0 = time.monotonic()
    with ThreadPoolExecutor(4, thread_name_prefix="test-run") as pool:
        runs = list(pool.map(lambda i: one_run(i, feed, 27), range(RUNS)))
    wall = time.monotonic() - t0
    for r in runs:
        print(f"run {r['run']:2d}: {r['ticks']:3d} ticks in {r['mission_s']:.2f} s, stop {r['stop_s']:.2f} s, "
              f"end delay {r['end_delay_s']:.2f} s, clients {','.join(r['kinds'])}; {r['out']}"
              + (f", dropped {r['dropped']}" if any(r["dropped"].values()) else ""))
    worst = max(runs, key=lambda r: r["end_delay_s"])
    line = (f"{len(runs)} runs in {wall:.1f} s; worst end delay {worst['end_delay_s']:.2f} s (run {worst['run']}), "
            f"bound {BOUND_S:.1f} s; longest recorder call {max(r['worst_call_s'] for r in runs) * 1e3:.1f} ms")
    print(line)
    measured(line)
    assert len(runs) >= 30
    for r in runs:
        assert r["end_delay_s"] <= BOUND_S, r
        assert not r["threads"], r
        assert r["free"], r
        assert r["worst_call_s"] < 2.0, r  # (the GIL's waits only: never a client's)
    time.sleep(0.2)
    left = [t.name for t in threading.enumerate() if t not in before]
    assert not left, left


# ---------------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def five_second_world(tmp_path_factory) -> Path:
    """The bundled default world with a 5 s time budget (a real mission of about 10 s wall)."""
    import shutil

    from sim.assets import default_world_path

    src = default_world_path()
    out = tmp_path_factory.mktemp("five-second-world")
    for f in src.parent.iterdir():
        if f.is_file():
            shutil.copy(f, out / f.name)
    doc = yaml.safe_load(src.read_text())
    doc["time_budget"] = 5
    (out / src.name).write_text(yaml.safe_dump(doc, sort_keys=False))
    return out / src.name


def test_mission_run_serve_ends_with_clients_that_left_or_never_read(five_second_world):
    """``mission run --serve --port 0`` on a real (5 s) mission with the issue's clients: one
    reads the start of the page and leaves, one the start of the stream and leaves, one asks for
    the stream and never reads, one never asks; the process exits within 5 s of the mission's
    last status line, and the port is free."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "mission", "run", "--world", str(five_second_world), "--serve",
                             "--port", "0"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    lines: list[tuple[float, str]] = []
    serving = threading.Event()

    def read_stderr():
        for line in proc.stderr:
            lines.append((time.monotonic(), line))
            if "web view at" in line:
                serving.set()
        serving.set()  # (the process ended without serving: the check below says so)

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    held = []
    try:
        serving.wait(600)  # a guard against a hang only, not a measure of speed
        assert any("web view at" in s for _, s in lines), lines
        port = int(re.search(r"127\.0\.0\.1:(\d+)/", next(s for _, s in lines if "web view at" in s)).group(1))
        page = connect(port)
        ask(page, "/")
        assert page.recv(300)
        page.close()
        held.append(connect(port))  # never asks
        s = connect(port, rcvbuf=4096)
        ask(s, "/stream")  # never reads
        held.append(s)
        s = connect(port)
        ask(s, "/stream")
        assert s.recv(400)
        s.close()
        proc.wait(timeout=240)
        exited = time.monotonic()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for s in held:
            s.close()
    reader.join(timeout=5)
    status = [t for t, s in lines if re.search(r"t=\s*\d+\.\d s", s)]
    assert proc.returncode in (0, 1), "".join(s for _, s in lines)[-2000:]
    assert status, "".join(s for _, s in lines)
    print(f"the process exited {exited - status[-1]:.2f} s after the mission's last status line")
    assert exited - status[-1] <= BOUND_S
    assert port_free(port)
