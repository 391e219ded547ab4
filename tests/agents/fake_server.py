"""A tiny stand-in for the fleet server's agent API, following docs/protocol.md.

It runs `http.server` in a thread on 127.0.0.1, stores samples idempotently by
(boot_id, seq), hands out whatever directive and stop flag a test sets, and can
go away and come back on the same port. With `keep_alive` it speaks HTTP/1.1 and
keeps connections open, as the fleet server does; it counts the connections it accepted,
and `close_idle_connections()` drops the open ones, as a server's keep-alive
timeout or a restart does.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

DEFAULT_CONFIG: dict[str, Any] = {
    "report_interval_idle_s": 1.0,
    "report_interval_moving_s": 0.2,
    "offline_after_s": 5.0,
    "lease_s": 10.0,
    "battery_low_pct": 25.0,
    "battery_target_pct": 90.0,
    "max_speed_mps": 1.8,
    "farm_boundary": None,
}


def now_iso() -> str:
    stamp = datetime.now(tz=UTC)
    return stamp.strftime("%Y-%m-%dT%H:%M:%S.") + f"{stamp.microsecond // 1000:03d}Z"


class FakeFleetServer:
    def __init__(self, key: str = "test-key") -> None:
        self.key = key
        self.samples: dict[tuple[str, int], dict[str, Any]] = {}
        self.duplicates = 0
        self.reports: list[dict[str, Any]] = []
        self.task_status: list[dict[str, Any]] = []
        self.frames: list[bytes] = []
        self.directive: dict[str, Any] | None = None
        self.stop = False
        self.config = dict(DEFAULT_CONFIG)
        self.port = 0
        self.broken_answers = 0  # answer this many reports with a 200 that is not JSON
        # Refuse a report as the real server does (400, nothing stored): called with the
        # report's body, it gives the problems ({"sample", "field", "message"}) or [].
        self.refuse: Callable[[dict[str, Any]], list[dict[str, Any]]] | None = None
        self.refused = 0
        self.set_aside: list[dict[str, Any]] = []  # the notices reports carried
        self.failures: list[int] = []  # answer the next reports with these statuses (503, ...)
        self.stalls = 0  # leave this many reports unanswered for `stall_s`
        self.stall_s = 0.0
        self.keep_alive = False
        self.prefix = ""  # served under this path, as behind a reverse proxy: "/fleet"
        self.connections = 0
        # The doorbell (POST /api/agent/v1/wait) is off unless a test turns it on:
        # then a 404, as from a server that has none.
        self.doorbell = False
        self.revision = 0
        self.wait_s = 0.5  # a real server waits 20 s; tests should not
        self.waits = 0
        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self._open: set[socket.socket] = set()
        self._httpd: ThreadingHTTPServer | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> FakeFleetServer:
        handler = type("Handler", (_Handler,), {"fake": self})
        ThreadingHTTPServer.allow_reuse_address = True
        self._httpd = ThreadingHTTPServer(("127.0.0.1", self.port), handler)
        self.port = self._httpd.server_address[1]
        threading.Thread(
            target=self._httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        ).start()
        return self

    def go_away(self) -> None:
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None

    def close_idle_connections(self) -> None:
        with self.lock:
            open_now, self._open = list(self._open), set()
        for conn in open_now:
            try:
                conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def command(self, *, stop: bool | None = None, directive: Any = ...) -> None:
        """The farmer gives a command: a new revision, and the doorbell rings."""
        with self.lock:
            if stop is not None:
                self.stop = stop
            if directive is not ...:
                self.directive = directive
            self.revision += 1
            self.changed.notify_all()

    def wait_answer(self, body: dict[str, Any]) -> dict[str, Any]:
        with self.lock:
            self.waits += 1
            self.changed.wait_for(lambda: self.revision != body.get("revision"), self.wait_s)
            return {"revision": self.revision, "server_time": now_iso()}

    def samples_in_order(self) -> list[dict[str, Any]]:
        with self.lock:
            return sorted(self.samples.values(), key=lambda s: (s["_boot"], s["seq"]))

    def latest_sample(self) -> dict[str, Any] | None:
        with self.lock:
            return (
                self.reports[-1]["samples"][-1]
                if self.reports and self.reports[-1]["samples"]
                else None
            )

    def problems(self, body: dict[str, Any]) -> list[dict[str, Any]]:
        return self.refuse(body) if self.refuse else []

    def answer(self, body: dict[str, Any]) -> dict[str, Any]:
        boot = body["boot_id"]
        with self.lock:
            self.reports.append(body)
            self.set_aside.extend(body.get("set_aside", []))
            for sample in body["samples"]:
                key = (boot, sample["seq"])
                if key in self.samples:
                    self.duplicates += 1
                    continue
                self.samples[key] = {**sample, "_boot": boot}
            self.task_status.extend(body.get("task_status", []))
            seqs = [seq for (b, seq) in self.samples if b == boot]
            return {
                "acked_seq": max(seqs) if seqs else None,
                "directive": self.directive,
                "stop": self.stop,
                "server_time": now_iso(),
                "config": self.config,
            }


class _Handler(BaseHTTPRequestHandler):
    fake: FakeFleetServer

    def log_message(self, format: str, *args: Any) -> None:  # quiet in tests
        pass

    def setup(self) -> None:
        super().setup()
        if self.fake.keep_alive:
            self.protocol_version = "HTTP/1.1"
        with self.fake.lock:
            self.fake.connections += 1
            self.fake._open.add(self.connection)

    def finish(self) -> None:
        with self.fake.lock:
            self.fake._open.discard(self.connection)
        try:
            super().finish()
        except OSError:
            pass  # the client went first (it timed out)

    def do_POST(self) -> None:
        if self.headers.get("Authorization") != f"Bearer {self.fake.key}":
            self._send(401, {"error": "unknown key"})
            return
        data = self.rfile.read(int(self.headers.get("Content-Length", 0)))
        prefix = self.fake.prefix
        path = self.path.removeprefix(prefix) if self.path.startswith(prefix) else "(elsewhere)"
        if path == "/api/agent/v1/camera":
            with self.fake.lock:
                self.fake.frames.append(data)
            self._send(204, None)
        elif path == "/api/agent/v1/report" and self._take("stalls"):
            time.sleep(self.fake.stall_s)  # the link has given up by now; nothing is stored
            self._send(503, {"error": "too late"})
        elif path == "/api/agent/v1/report" and self.fake.failures:
            self._send(self.fake.failures.pop(0), {"error": "the server is not well"})
        elif path == "/api/agent/v1/report" and self.fake.broken_answers > 0:
            self.fake.broken_answers -= 1
            self._send_raw(200, b"<html>a proxy's error page</html>")
        elif path == "/api/agent/v1/report":
            self._report(json.loads(data))
        elif path == "/api/agent/v1/wait" and self.fake.doorbell:
            self._send(200, self.fake.wait_answer(json.loads(data)))
        else:
            self._send(404, {"error": "not found"})

    def _report(self, body: dict[str, Any]) -> None:
        problems = self.fake.problems(body)
        if problems:  # nothing of it is stored, as the real server's atomic batch
            with self.fake.lock:
                self.fake.refused += 1
            self._send(400, {"error": "invalid report", "problems": problems})
        else:
            self._send(200, self.fake.answer(body))

    def _take(self, counter: str) -> bool:
        with self.fake.lock:
            left = getattr(self.fake, counter)
            if left > 0:
                setattr(self.fake, counter, left - 1)
            return left > 0

    def _send(self, status: int, body: dict[str, Any] | None) -> None:
        self._send_raw(status, b"" if body is None else json.dumps(body).encode())

    def _send_raw(self, status: int, payload: bytes) -> None:
        try:
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)
        except OSError:
            self.close_connection = True  # the client went first (it timed out)
