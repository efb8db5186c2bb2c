"""``mission run --serve``: the web view served while the mission runs, updated live.

The recorder hands every message it writes to ``LiveView.message`` and says when a tick is done
(``tick_done``) and when it closes (``closed``). Those never wait: a tick's messages go, as one
item, on a bounded queue (``LiveLimits.queue_ticks``); when the queue is full the tick is dropped
and counted (``LiveView.dropped``), and the view shows it as a tick where nothing changed. A
feeder thread turns the queue into the view's chunks (``mission.web.data.ViewBuilder``), one about
every ``interval`` seconds of wall time; the HTTP server (the standard library's
``ThreadingHTTPServer``, bound to 127.0.0.1 only) serves the page at ``/`` and the chunks at
``/stream`` as server-sent events: all of them from the start (or from ``Last-Event-ID`` when the
browser reconnects), then each new one as it is made, then an ``end`` event once the mission is
over. The page keeps every chunk, so its slider can look back while the run goes on.

No client can hold the mission: every read and write on a client's socket times out
(``LiveLimits.client_timeout``), and ``stop()`` is bounded (``LiveLimits.stop_bound``): the feeder
gets ``drain`` seconds to finish (what it has not built by then is dropped, counted), the streams
``end_grace`` seconds to send their ``end`` event, then every client's socket is shut down (a
thread blocked writing to a client that stopped reading returns at once), the listening socket
closed and every thread joined with a timeout. All the threads are daemons.
"""

from __future__ import annotations

import json
import queue
import socket
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from mission.web.data import VIEW_TOPICS, ViewBuilder
from mission.web.page import render

HOST = "127.0.0.1"
#: messages a dropped tick keeps for the next one: the view cannot be drawn without them
STICKY_TOPICS = frozenset({"/meta", "/tree/structure", "/map", "/truth/objects"})


@dataclass(frozen=True)
class LiveLimits:
    """The live server's bounds (seconds of wall time, counts).

    Args:
        queue_ticks: ticks waiting for the feeder; a tick more is dropped (counted), never waited for.
        client_timeout: a read of a request or a write to a client that takes longer drops the client.
        keepalive: a comment on an idle stream this often (keeps proxies and browsers from closing it).
        poll: how often the server's and the streams' loops look whether they should stop.
        drain: at ``stop()``, how long the feeder may take to build what is still queued.
        end_grace: at ``stop()``, how long the streams may take to send their last chunks and ``end``.
        join: at ``stop()``, how long each of the server's own threads is waited for at most.
    """

    queue_ticks: int = 1000
    client_timeout: float = 5.0
    keepalive: float = 10.0
    poll: float = 0.1
    drain: float = 2.0
    end_grace: float = 1.0
    join: float = 0.5

    @property
    def stop_bound(self) -> float:
        """The most ``stop()`` takes (the drain, the grace, the feeder's, the server's and the
        clients' joins)."""
        return self.drain + self.end_grace + 3 * self.join


class LiveView:
    """The live page's server and feeder. ``port`` 0: a free one (``self.port`` says which).

    Raises OSError when the port cannot be listened on (in use, not allowed)."""

    def __init__(self, port: int = 8765, *, interval: float = 0.5, title: str = "mission: live view",
                 limits: LiveLimits = LiveLimits()):
        self.interval = interval
        self.limits = limits
        self.builder = ViewBuilder()
        self.chunks: list[str] = []
        self.ended = False
        #: what did not reach the view: ticks (and their messages) dropped with the queue full or
        #: left unbuilt at stop(); client connections dropped because a read or write timed out
        self.dropped = {"ticks": 0, "messages": 0, "clients": 0}
        self._cond = threading.Condition()
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, limits.queue_ticks))
        self._batch: list[tuple[str, dict]] = []  # this tick's messages (the mission's thread only)
        self._gap: list[float] = []  # times of the ticks dropped since the last one queued
        self._closed = threading.Event()
        self._abandon = threading.Event()  # the feeder stops building (stop() ran out of drain time)
        self._stopping = False
        self._streaming: set[threading.Thread] = set()  # the client threads inside stream()
        self._page = render(None, title=title, live=True).encode("utf-8")
        self._topics = frozenset(VIEW_TOPICS)
        self._server = _Server((HOST, port), _handler(self), self)
        self.port = self._server.server_address[1]
        self._feeder = threading.Thread(target=self._feed, name=f"view-{self.port}-feeder", daemon=True)
        self._serving = threading.Thread(target=self._serve, name=f"view-{self.port}-server", daemon=True)

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def start(self) -> None:
        self._serving.start()
        self._feeder.start()

    # ------------------------------------------------------------------ the recorder's side (never waits)
    def message(self, topic: str, msg: dict) -> None:
        if topic in self._topics:
            self._batch.append((topic, msg))

    def tick_done(self) -> None:
        batch, self._batch = self._batch, []
        try:
            self._queue.put_nowait((self._gap, batch))
        except queue.Full:
            self._drop(batch)
        else:
            self._gap = []

    def _drop(self, batch: list) -> None:
        tree = [m for topic, m in batch if topic == "/tree"]
        self.dropped["ticks"] += len(tree)
        self._gap.extend(float(m["time"]) for m in tree)
        keep = [(topic, m) for topic, m in batch if topic in STICKY_TOPICS]
        self.dropped["messages"] += len(batch) - len(keep)
        self._batch = keep + self._batch

    def closed(self) -> None:
        if self._closed.is_set():
            return
        if self._batch:  # (messages after the last tick: none from the recorder)
            self.tick_done()
        self._closed.set()  # (from now on the feeder owns ``_gap``: the ticks dropped last)

    # ------------------------------------------------------------------ the feeder
    def _feed(self) -> None:
        last = 0.0
        while not self._abandon.is_set():
            try:
                gap, batch = self._queue.get(timeout=self.limits.poll)
            except queue.Empty:
                if self._closed.is_set() and self._queue.empty():
                    break
                continue
            self._build(gap, batch)
            now = time.monotonic()
            if now - last >= self.interval:
                last = now
                self._publish()
        if not self._abandon.is_set():  # the ticks dropped at the end, after the last one queued
            gap, self._gap = self._gap, []
            self._build(gap, [])
        self._publish()
        with self._cond:
            self.ended = True
            self._cond.notify_all()

    def _build(self, gap: list[float], batch: list) -> None:
        for t in gap:
            self.builder.skip(t)
        for topic, msg in batch:
            self.builder.add(topic, msg)

    def _publish(self) -> None:
        chunk = self.builder.chunk()
        if len(chunk) <= 2 and not chunk.get("t"):  # (only k0 and an empty t: nothing new)
            return
        text = json.dumps(chunk, separators=(",", ":"))
        with self._cond:
            self.chunks.append(text)
            self._cond.notify_all()

    # ------------------------------------------------------------------ the server
    def _serve(self) -> None:
        self._server.timeout = self.limits.poll
        try:
            while not self._stopping:
                self._server.handle_request()  # (one connection accepted, or ``poll`` seconds passed)
        except (OSError, ValueError):  # (the listening socket closed under it: stop() gave up waiting)
            if not self._stopping:
                raise

    def stop(self) -> None:
        """After the mission, in at most ``limits.stop_bound`` seconds whatever the clients do:
        the last chunk and the ``end`` event out, then every connection and the server closed,
        every thread of the view joined."""
        lim = self.limits
        self.closed()
        if self._feeder.ident is not None:  # (started)
            self._feeder.join(timeout=lim.drain)
            if self._feeder.is_alive():  # what it has not built by now is dropped
                self._abandon.set()
                self._feeder.join(timeout=lim.join)
        while True:
            try:
                gap, batch = self._queue.get_nowait()
            except queue.Empty:
                break
            self.dropped["ticks"] += sum(topic == "/tree" for topic, _ in batch)  # (the gap's are counted)
            self.dropped["messages"] += len(batch)
        with self._cond:
            self.ended = True
            self._cond.notify_all()
        deadline = time.monotonic() + lim.end_grace  # the streams write their last chunks and end
        with self._cond:
            streams = list(self._streaming)
        for t in streams:
            t.join(timeout=max(0.0, deadline - time.monotonic()))
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        self._server.close_clients()
        if self._serving.ident is not None:
            self._serving.join(timeout=lim.join)
        self._server.server_close()
        deadline = time.monotonic() + lim.join
        for t in self._server.client_threads():
            t.join(timeout=max(0.0, deadline - time.monotonic()))

    def threads(self) -> list[threading.Thread]:
        """The view's threads still alive (none after ``stop()``)."""
        return [t for t in (self._serving, self._feeder, *self._server.client_threads()) if t.is_alive()]

    # ------------------------------------------------------------------ a stream
    def stream(self, write, start: int) -> None:
        """Chunks ``start``, ``start + 1``, ... as server-sent events, new ones as they come, then
        ``end``; ``write`` raises OSError when the browser has gone (or did not read in time)."""
        me = threading.current_thread()
        with self._cond:
            self._streaming.add(me)
        try:
            self._stream(write, start)
        finally:
            with self._cond:
                self._streaming.discard(me)

    def _stream(self, write, start: int) -> None:
        i, quiet_since = start, time.monotonic()
        while True:
            with self._cond:
                if i >= len(self.chunks) and not self.ended and not self._stopping:
                    self._cond.wait(timeout=self.limits.poll)
                new, ended, stopping = self.chunks[i:], self.ended, self._stopping
            if new:
                write("".join(f"id: {i + j}\ndata: {text}\n\n" for j, text in enumerate(new)))
                i += len(new)
                quiet_since = time.monotonic()
            elif ended:
                write("event: end\ndata: {}\n\n")
                return
            elif stopping:
                return
            elif time.monotonic() - quiet_since >= self.limits.keepalive:
                write(": still running\n\n")  # (a comment: keeps the connection open)
                quiet_since = time.monotonic()


class _Server(ThreadingHTTPServer):
    """``ThreadingHTTPServer`` that knows its clients: each connection's daemon thread and socket,
    so that ``LiveView.stop`` can shut the sockets down and join the threads."""

    daemon_threads = True
    block_on_close = False  # (stop() joins the clients itself, each with a timeout)

    def __init__(self, address, handler, view: LiveView):
        self.view = view
        self._clients: dict[threading.Thread, socket.socket] = {}
        self._lock = threading.Lock()
        super().__init__(address, handler)

    def process_request(self, request, client_address):
        t = threading.Thread(target=self.process_request_thread, args=(request, client_address),
                             name=f"view-{self.server_address[1]}-client-{client_address[1]}", daemon=True)
        with self._lock:
            if self.view._stopping:  # (accepted as the server closes: no thread for it)
                self.shutdown_request(request)
                return
            self._clients[t] = request
        t.start()

    def process_request_thread(self, request, client_address):
        try:
            super().process_request_thread(request, client_address)
        finally:
            with self._lock:
                self._clients.pop(threading.current_thread(), None)

    def handle_error(self, request, client_address):
        import sys

        if isinstance(sys.exc_info()[1], OSError):  # a client that went away or timed out: not an error
            return
        super().handle_error(request, client_address)

    def client_threads(self) -> list[threading.Thread]:
        with self._lock:
            return list(self._clients)

    def close_clients(self) -> None:
        """Every client's socket shut down: a read or a write blocked on it returns at once."""
        with self._lock:
            socks = list(self._clients.values())
        for s in socks:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:  # (already gone)
                pass


def _handler(view: LiveView):
    class Handler(BaseHTTPRequestHandler):
        timeout = view.limits.client_timeout  # every read and write on the socket (StreamRequestHandler)

        def do_GET(self):  # noqa: N802 - http.server's name
            try:
                self._get()
            except TimeoutError:  # the client stopped reading (or never sent its request)
                with view._cond:
                    view.dropped["clients"] += 1
                self.close_connection = True
            except OSError:  # the browser went away
                self.close_connection = True

        def _get(self) -> None:
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html", "/view.html"):
                self._send(200, "text/html; charset=utf-8", view._page)
            elif path == "/stream":
                try:
                    start = int(self.headers.get("Last-Event-ID", "-1")) + 1
                except ValueError:
                    start = 0
                self.send_response(200)
                self.send_header("Content-Type", "text/event-stream")
                self.send_header("Cache-Control", "no-cache")
                self.end_headers()

                def write(text: str) -> None:
                    self.wfile.write(text.encode("utf-8"))
                    self.wfile.flush()

                view.stream(write, max(0, start))
            else:
                self._send(404, "text/plain; charset=utf-8", b"not found\n")

        def _send(self, code: int, kind: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format, *args):  # noqa: A002 - quiet: the mission's status line is on stderr
            pass

    return Handler
