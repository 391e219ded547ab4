"""A tiny stand-in for the fleet server's agent API, following docs/protocol.md.

It runs `http.server` in a thread on 127.0.0.1, stores samples idempotently by
(boot_id, seq), hands out whatever directive and stop flag a test sets, and can
go away and come back on the same port.
"""

from __future__ import annotations

import json
import threading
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
        self.lock = threading.Lock()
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

    def answer(self, body: dict[str, Any]) -> dict[str, Any]:
        boot = body["boot_id"]
        with self.lock:
            self.reports.append(body)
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

    def do_POST(self) -> None:
        if self.headers.get("Authorization") != f"Bearer {self.fake.key}":
            self._send(401, {"error": "unknown key"})
            return
        data = self.rfile.read(int(self.headers.get("Content-Length", 0)))
        if self.path == "/api/agent/v1/camera":
            with self.fake.lock:
                self.fake.frames.append(data)
            self._send(204, None)
        elif self.path == "/api/agent/v1/report" and self.fake.broken_answers > 0:
            self.fake.broken_answers -= 1
            self._send_raw(200, b"<html>a proxy's error page</html>")
        elif self.path == "/api/agent/v1/report":
            self._send(200, self.fake.answer(json.loads(data)))
        else:
            self._send(404, {"error": "not found"})

    def _send(self, status: int, body: dict[str, Any] | None) -> None:
        self._send_raw(status, b"" if body is None else json.dumps(body).encode())

    def _send_raw(self, status: int, payload: bytes) -> None:
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)
