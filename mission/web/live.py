"""``mission run --serve``: the web view served while the mission runs, updated live.

The recorder hands every message it writes to ``LiveView.message`` and says when a tick is done
(``tick_done``) and when it closes (``closed``); those only put the message on a queue, so the run
loop does not wait for the page. A feeder thread turns the queue into the view's chunks
(``mission.web.data.ViewBuilder``), one about every ``interval`` seconds of wall time; the HTTP
server (the standard library's ``ThreadingHTTPServer``, bound to 127.0.0.1 only) serves the page
at ``/`` and the chunks at ``/stream`` as server-sent events: all of them from the start (or from
``Last-Event-ID`` when the browser reconnects), then each new one as it is made, then an ``end``
event once the mission is over. The page keeps every chunk, so its slider can look back while the
run goes on.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from mission.web.data import VIEW_TOPICS, ViewBuilder
from mission.web.page import render

HOST = "127.0.0.1"
_TICK, _END = object(), object()


class LiveView:
    """The live page's server and feeder. ``port`` 0: a free one (``self.port`` says which).

    Raises OSError when the port cannot be listened on (in use, not allowed)."""

    def __init__(self, port: int = 8765, *, interval: float = 0.5, title: str = "mission: live view"):
        self.interval = interval
        self.builder = ViewBuilder()
        self.chunks: list[str] = []
        self.ended = False
        self._cond = threading.Condition()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._page = render(None, title=title, live=True).encode("utf-8")
        self._topics = frozenset(VIEW_TOPICS)
        self._server = ThreadingHTTPServer((HOST, port), _handler(self))
        self._server.daemon_threads = True
        self.port = self._server.server_address[1]
        self._threads: list[threading.Thread] = []

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def start(self) -> None:
        for target, name in ((self._server.serve_forever, "view-server"), (self._feed, "view-feeder")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    # ------------------------------------------------------------------ the recorder's side
    def message(self, topic: str, msg: dict) -> None:
        if topic in self._topics:
            self._queue.put((topic, msg))

    def tick_done(self) -> None:
        self._queue.put(_TICK)

    def closed(self) -> None:
        self._queue.put(_END)

    # ------------------------------------------------------------------ the feeder
    def _feed(self) -> None:
        last = 0.0
        while True:
            item = self._queue.get()
            if item is _END:
                break
            if item is _TICK:
                now = time.monotonic()
                if now - last >= self.interval:
                    last = now
                    self._publish()
                continue
            self.builder.add(*item)
        self._publish()
        with self._cond:
            self.ended = True
            self._cond.notify_all()

    def _publish(self) -> None:
        chunk = self.builder.chunk()
        if len(chunk) <= 2 and not chunk.get("t"):  # (only k0 and an empty t: nothing new)
            return
        text = json.dumps(chunk, separators=(",", ":"))
        with self._cond:
            self.chunks.append(text)
            self._cond.notify_all()

    def stop(self, linger: float = 2.0) -> None:
        """After the mission: the last chunk and the ``end`` event out (waiting up to ``linger``
        seconds for the feeder), then the server closed."""
        self.closed()
        feeder = next((t for t in self._threads if t.name == "view-feeder"), None)
        if feeder is not None:
            feeder.join(timeout=linger)
        with self._cond:
            self.ended = True
            self._cond.notify_all()
        time.sleep(0.2)  # (the streams write their end event)
        self._server.shutdown()
        self._server.server_close()

    # ------------------------------------------------------------------ a stream
    def stream(self, write, start: int) -> None:
        """Chunks ``start``, ``start + 1``, ... as server-sent events, new ones as they come, then
        ``end``; ``write`` raises OSError when the browser has gone."""
        i = start
        while True:
            with self._cond:
                while i >= len(self.chunks) and not self.ended:
                    if not self._cond.wait(timeout=10.0):
                        break
                new, ended = self.chunks[i:], self.ended
            if new:
                write("".join(f"id: {i + j}\ndata: {text}\n\n" for j, text in enumerate(new)))
                i += len(new)
            elif ended:
                write("event: end\ndata: {}\n\n")
                return
            else:
                write(": still running\n\n")  # (a comment: keeps the connection open)


def _handler(view: LiveView):
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 - http.server's name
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

                try:
                    view.stream(write, max(0, start))
                except OSError:  # the browser went away
                    pass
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
