"""`shelterbot trace view --live URL`: the trace viewer's page fed by a running robot.

A thread watches the run (`live_client`) and, a few times a second, turns what arrived into the
page's rows with the same code that reads a trace file (`viewer.view_data`). A local HTTP server
(127.0.0.1) serves the page and streams those rows to it as server-sent events; a page that opens
late, or reconnects, is sent what it has not seen. The page keeps working when the run ends or the
connection drops, and says which.
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from ..engine.trace import TOPIC_EVENTS, TOPIC_LOG, TraceData
from . import viewer

FLUSH_S = 0.25  # how often new rows go to the page
_APPENDED = (
    *("trees", "status", "board", "tick_time", "events", "logs", "blocks"),
    *("truth", "estimate", "particles", "paths", "sonar", "images"),
)


class LiveFeed:
    """What a live run sent, as the page's rows: `updates` holds every update in order (JSON)."""

    def __init__(self, url: str):
        self.url = url
        self.changed = threading.Condition()
        self.updates: list[str] = []
        self.closing = False
        self._pending = TraceData(Path(url))
        self._truth: list[list] = []
        self._estimate: list[list] = []
        self._board: list[list] = []
        self._plotted: dict[str, float] = {}
        self._arena: dict[str, Any] = viewer.view_data(TraceData(Path(url)))["arena"]
        self._meta = {"file": url, "complete": False, "live": True, "period_s": 0.1, "last_tick": 0, "duration_s": 0}
        self._stopped = ""
        self._seen: set[tuple] = set()
        self.state = self._state("connecting", f"waiting for the run at {url}")

    @staticmethod
    def _state(state: str, text: str) -> dict[str, str]:
        return {"state": state, "text": text}

    def first_page(self) -> dict[str, Any]:
        """The page's data before anything arrived: empty streams, marked live."""
        data = viewer.view_data(TraceData(Path(self.url)))
        data["meta"] = dict(self._meta)
        return data

    def receive(self, message: Any) -> bool:
        """Keep one message (called from the watching thread); never asks the watch to stop."""
        if message.topic in (TOPIC_EVENTS, TOPIC_LOG):  # sent again when another client subscribes
            key = (message.topic, message.log_time_s, json.dumps(message.message, sort_keys=True))
            if key in self._seen:
                return self.closing
            self._seen.add(key)
        with self.changed:
            self._pending.messages.setdefault(message.topic, []).append((message.log_time_s, message.message))
            if message.topic == TOPIC_EVENTS and message.message.get("event") == "stop":
                self._stopped = str(message.message.get("reason", ""))
        return self.closing

    def set_state(self, state: str, text: str) -> None:
        with self.changed:
            self.state = self._state(state, text)
        self.flush(force=True)

    def flush(self, force: bool = False) -> None:
        """Turn the messages that arrived since the last flush into one update for the pages."""
        with self.changed:
            pending, self._pending = self._pending, TraceData(Path(self.url))
        if not pending.messages and not force:
            return
        rows = viewer.view_data(pending)
        self._truth += rows["truth"]
        self._estimate += rows["estimate"]
        self._board += [[t, m["values"]] for t, m in pending.topic(viewer.TOPIC_BLACKBOARD)]
        meta = rows["meta"]
        if meta["last_tick"] > self._meta["last_tick"]:
            self._meta["last_tick"] = meta["last_tick"]
        if len(rows["tick_time"]) > 2:
            self._meta["period_s"] = meta["period_s"]
        self._meta["duration_s"] = round(self._meta["last_tick"] * self._meta["period_s"], 2)
        self._meta["complete"] = bool(self._stopped)
        replace: dict[str, Any] = {"meta": dict(self._meta)}
        if any(rows["arena"].values()):
            self._arena = rows["arena"]
        replace["bounds"] = viewer.bounds(self._arena, self._truth or self._estimate)
        replace["arena"] = self._arena
        if pending.topic("/robot/profile"):
            replace["robot"] = rows["robot"]
        plots = {}
        for name, plot in viewer.plots(self._truth, self._estimate, self._board).items():
            after = self._plotted.get(name, -1.0)
            plots[name] = [row for row in plot["rows"] if row[0] > after]
            if plots[name]:
                self._plotted[name] = plots[name][-1][0]
        update = {
            "append": {key: rows[key] for key in _APPENDED if rows[key]},
            "replace": replace,
            "plots": plots,
            "state": self.state,
        }
        with self.changed:
            self.updates.append(json.dumps(update, separators=(",", ":"), allow_nan=False))
            self.changed.notify_all()

    def watch(self) -> None:
        """Follow the run until it ends or the connection drops (runs in its own thread)."""
        from .live_client import watch

        def first(message: Any) -> bool:
            if self.state["state"] == "connecting":
                with self.changed:
                    self.state = self._state("connected", f"live: {self.url}")
            return self.receive(message)

        try:
            why = watch(self.url, first, connect_s=3600)
        except OSError as exc:
            self.set_state("lost", f"cannot reach the run at {self.url} ({exc.strerror or exc})")
            return
        if self._stopped:
            self.set_state("ended", f"the run ended ({self._stopped or 'stopped'}): the whole run is here")
        elif why == "closed":
            self.set_state("lost", "the connection to the run was lost: showing what was received")

    def pump(self) -> None:
        """Flush every FLUSH_S until closing (runs in its own thread)."""
        while not self.closing:
            time.sleep(FLUSH_S)
            self.flush()


class _Handler(BaseHTTPRequestHandler):
    feed: LiveFeed
    page: bytes

    def log_message(self, format: str, *args: Any) -> None:  # the terminal stays quiet
        return

    def do_GET(self) -> None:
        if self.path in ("/", "/index.html"):
            self._send(200, "text/html; charset=utf-8", self.page)
        elif self.path == "/events":
            self._events()
        elif self.path == "/favicon.ico":
            self._send(204, "image/x-icon", b"")
        else:
            self._send(404, "text/plain", b"not found")

    def _send(self, code: int, kind: str, body: bytes) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def _events(self) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-cache")
        self.end_headers()
        sent = int(self.headers.get("Last-Event-ID", "-1")) + 1  # a reconnecting page resumes
        feed = self.feed
        try:
            while not feed.closing:
                with feed.changed:
                    while len(feed.updates) <= sent and not feed.closing:
                        feed.changed.wait(timeout=1.0)
                    batch = feed.updates[sent:]
                for update in batch:
                    self.wfile.write(f"id: {sent}\ndata: {update}\n\n".encode())
                    sent += 1
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError):
            return


def serve(url: str, host: str = "127.0.0.1", port: int = 0) -> tuple[ThreadingHTTPServer, LiveFeed]:
    """Start following the run at `url` and serving its page; returns the server (not yet serving
    requests: call `serve_forever`) and the feed. `server.server_address` says where it listens."""
    feed = LiveFeed(url)
    page = viewer.page_html_of(feed.first_page(), f"live {url}").encode()
    handler = type("LiveHandler", (_Handler,), {"feed": feed, "page": page})
    server = ThreadingHTTPServer((host, port), handler)
    server.daemon_threads = True
    threading.Thread(target=feed.watch, name="live-watch", daemon=True).start()
    threading.Thread(target=feed.pump, name="live-pump", daemon=True).start()
    return server, feed
