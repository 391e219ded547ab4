"""The link to the server: store-and-forward reports, directives in the answer.

Every sample goes to a bounded on-disk buffer (SQLite) first and leaves it
only when the server has answered 200 to the report that carried it, so
nothing is lost while the server is away; batches go oldest first when it
returns. A background thread does the HTTP so a slow server never stalls the
control loop; the agent loop reads `latest_answer` and `seconds_since_answer`.
See docs/protocol.md for the wire format.
"""

from __future__ import annotations

import http.client
import json
import logging
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agents.clock import Clock
from agents.doorbell import Doorbell
from agents.http_session import Backoff, HttpSession, json_body

log = logging.getLogger(__name__)

REPORT_PATH = "/api/agent/v1/report"
CAMERA_PATH = "/api/agent/v1/camera"
MIN_GAP_S = 0.03
MAX_BATCH = 50  # far below the server's 500, and what the design asks vehicles to send
TERMINAL_STATUSES = ("succeeded", "failed")


def new_boot_id() -> str:
    return secrets.token_hex(8)


class SampleBuffer:
    """Samples waiting for the server, on disk, oldest first, at most `capacity`.

    When full the oldest sample is dropped (and counted): a vehicle that has
    been cut off for hours keeps its most recent track.
    """

    def __init__(self, path: str = ":memory:", capacity: int = 200_000) -> None:
        self.capacity = capacity
        self.dropped = 0
        self._lock = threading.Lock()
        self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS sample ("
            " id INTEGER PRIMARY KEY AUTOINCREMENT, boot_id TEXT NOT NULL,"
            " seq INTEGER NOT NULL, body TEXT NOT NULL, UNIQUE (boot_id, seq))"
        )

    def put(self, boot_id: str, sample: dict[str, Any]) -> None:
        with self._lock:
            self._db.execute(
                "INSERT OR IGNORE INTO sample (boot_id, seq, body) VALUES (?, ?, ?)",
                (boot_id, sample["seq"], json.dumps(sample)),
            )
            self._trim()

    def _trim(self) -> None:
        excess = self._count() - self.capacity
        if excess > 0:
            self._db.execute(
                "DELETE FROM sample WHERE id IN (SELECT id FROM sample ORDER BY id LIMIT ?)",
                (excess,),
            )
            self.dropped += excess

    def _count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM sample").fetchone()[0])

    def count(self) -> int:
        with self._lock:
            return self._count()

    def oldest_batch(self, limit: int = MAX_BATCH) -> tuple[str | None, list[int], list[dict]]:
        """The oldest samples of one boot (a report carries one boot_id)."""
        with self._lock:
            first = self._db.execute("SELECT boot_id FROM sample ORDER BY id LIMIT 1").fetchone()
            if first is None:
                return None, [], []
            rows = self._db.execute(
                "SELECT id, body FROM sample WHERE boot_id = ? ORDER BY id LIMIT ?",
                (first[0], limit),
            ).fetchall()
        return first[0], [row[0] for row in rows], [json.loads(row[1]) for row in rows]

    def remove(self, ids: list[int]) -> None:
        if not ids:
            return
        with self._lock:
            self._db.executemany("DELETE FROM sample WHERE id = ?", [(i,) for i in ids])

    def close(self) -> None:
        with self._lock:
            self._db.close()


@dataclass
class LinkStats:
    produced: int = 0
    posts_ok: int = 0
    posts_failed: int = 0
    rejected_samples: int = 0
    frames_sent: int = 0
    last_error: str = ""


class Link:
    """Reports to the server from a background thread; never blocks the caller."""

    def __init__(
        self,
        server_url: str,
        key: str,
        clock: Clock,
        buffer: SampleBuffer | None = None,
        boot_id: str | None = None,
        m2m_endpoint: dict[str, Any] | None = None,
        idle_interval_s: float = 1.0,
        timeout_s: float = 3.0,
        doorbell: bool = True,
    ) -> None:
        self.boot_id = boot_id or new_boot_id()
        self.buffer = buffer or SampleBuffer()
        self.clock = clock
        self.m2m_endpoint = m2m_endpoint
        self.idle_interval_s = idle_interval_s
        self.stats = LinkStats()
        self.backoff = Backoff()
        self.latest_answer: dict[str, Any] | None = None
        self.answer_count = 0
        self._last_answer_at: float | None = None  # virtual time
        self._seq = 0
        self._status: dict[tuple[int, int], dict[str, Any]] = {}
        self._frame: bytes | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._rung = threading.Event()
        self._stop = threading.Event()
        self._client = HttpSession(server_url, {"Authorization": f"Bearer {key}"}, timeout_s)
        self._thread = threading.Thread(target=self._run, name="link", daemon=True)
        self.answer_hooks: list[Callable[[dict[str, Any]], None]] = []
        self.doorbell = Doorbell(server_url, key, self.ring) if doorbell else None

    # --- called from the agent loop ---------------------------------------------------

    def start(self) -> Link:
        self._thread.start()
        if self.doorbell:
            self.doorbell.start()
        return self

    def ring(self) -> None:
        """The server has a new command for us: report now, its answer brings it."""
        self._rung.set()
        self._wake.set()

    def submit(self, sample: dict[str, Any]) -> int:
        """Stamp the sample with the next seq and keep it on disk until stored."""
        with self._lock:
            seq = self._seq
            self._seq += 1
        self.buffer.put(self.boot_id, {**sample, "seq": seq})
        self.stats.produced += 1
        self._wake.set()
        return seq

    def report_task_status(
        self, task_id: int, revision: int, status: str, progress: float, message: str = ""
    ) -> None:
        entry = {
            "task_id": task_id,
            "revision": revision,
            "status": status,
            "progress": round(min(1.0, max(0.0, progress)), 4),
            "message": message[:500],
        }
        with self._lock:
            self._status[(task_id, revision)] = entry
        self._wake.set()

    def send_camera_frame(self, jpeg: bytes) -> None:
        """Queue a frame; only the latest one matters, so a newer one replaces it."""
        with self._lock:
            self._frame = jpeg
        self._wake.set()

    def seconds_since_answer(self) -> float:
        """Virtual seconds since the server last answered 200 (inf before the first)."""
        with self._lock:
            last = self._last_answer_at
        return float("inf") if last is None else self.clock.now() - last

    def close(self, flush_timeout_s: float = 0.0) -> None:
        """Stop the thread, first trying for a while to deliver what is buffered."""
        deadline = time.monotonic() + flush_timeout_s
        while self.buffer.count() and time.monotonic() < deadline:
            self._wake.set()
            time.sleep(0.05)
        self._stop.set()
        self._wake.set()
        self._rung.set()
        if self.doorbell:
            self.doorbell.close()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        if self.doorbell:
            self.doorbell.join(timeout_s=2.0)
        self._client.close()

    # --- the sender thread ------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(timeout=self.idle_interval_s / self.clock.speedup)
            self._wake.clear()
            if self._stop.is_set():
                return
            delay = self._send_once()
            if delay:
                # A ring says the server is back: try again at once.
                self._rung.wait(delay)
                self._wake.set()  # try again as soon as the back-off is over
                continue
            if self.buffer.count():
                self._wake.set()  # more backlog: keep draining, oldest first
            # A short breath between posts lets samples gather into batches when the
            # simulator runs fast; at 5 Hz real time it is far below the report interval.
            # A ring cuts it short: a Stop should not wait for a breath.
            self._rung.wait(MIN_GAP_S)
            self._rung.clear()

    def _send_once(self) -> float:
        """One report (and maybe a camera frame). Returns a back-off delay on failure."""
        try:
            self._post_report()
            self._post_frame()
        except (OSError, http.client.HTTPException, ServerRefused) as exc:
            # Refused, reset, timed out, unresolvable, a broken answer: keep the samples.
            return self._failed(str(exc))
        except Exception as exc:  # a bug or a corrupt answer must not end the link thread
            log.exception("report failed unexpectedly")
            return self._failed(repr(exc))
        self.backoff.reset()
        return 0.0

    def _failed(self, error: str) -> float:
        self.stats.posts_failed += 1
        self.stats.last_error = error[:200]
        delay = self.backoff.fail()
        log.info("server unreachable (%s); retrying in %.1f s", error, delay)
        return delay

    def _post_report(self) -> None:
        boot_id, ids, samples = self.buffer.oldest_batch()
        with self._lock:
            statuses = list(self._status.values())
        body: dict[str, Any] = {
            "boot_id": boot_id or self.boot_id,
            "samples": samples,
            "task_status": statuses,
        }
        if self.m2m_endpoint:
            body["m2m"] = self.m2m_endpoint
        answer = self._client.post(REPORT_PATH, json_body(body), "application/json")
        if answer.status_code == 400 and samples:
            # The server will never take this batch; keeping it would block the queue.
            log.error("server rejected %d samples: %s", len(samples), answer.text[:500])
            self.stats.rejected_samples += len(samples)
            self.buffer.remove(ids)
            return
        if answer.status_code != 200:
            raise ServerRefused(f"report answered {answer.status_code}")
        try:
            body = answer.json()
        except ValueError:  # a proxy's error page with a 200, say
            raise ServerRefused("the report answer is not JSON") from None
        if not isinstance(body, dict):
            raise ServerRefused("the report answer is not a JSON object")
        self.buffer.remove(ids)
        self._forget_delivered(statuses)
        self._take_answer(body)

    def _forget_delivered(self, sent: list[dict[str, Any]]) -> None:
        with self._lock:
            for entry in sent:
                key = (entry["task_id"], entry["revision"])
                # Only if unchanged meanwhile; a terminal status need not be repeated.
                if self._status.get(key) is entry and entry["status"] in TERMINAL_STATUSES:
                    del self._status[key]

    def _take_answer(self, answer: dict[str, Any]) -> None:
        with self._lock:
            self.latest_answer = answer
            self.answer_count += 1
            self._last_answer_at = self.clock.now()
        self.stats.posts_ok += 1
        for hook in self.answer_hooks:
            hook(answer)

    def _post_frame(self) -> None:
        with self._lock:
            frame, self._frame = self._frame, None
        if frame is None:
            return
        answer = self._client.post(CAMERA_PATH, frame, "image/jpeg")
        if answer.status_code >= 400:
            log.warning("camera frame refused: %s", answer.status_code)
        else:
            self.stats.frames_sent += 1


class ServerRefused(Exception):
    """A 5xx or auth failure: keep the samples and try again later."""
