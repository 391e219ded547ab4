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
import math
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agents.clock import Clock
from agents.doorbell import Doorbell
from agents.http_session import Backoff, HttpAnswer, HttpSession, json_body
from agents.protocol import CAMERA_PATH, REPORT_PATH, TERMINAL_STATUSES

log = logging.getLogger(__name__)

MIN_GAP_S = 0.03
MAX_BATCH = 50  # far below the server's 500, and what the design asks vehicles to send
MAX_NOTICES = 50  # set-aside samples told to the server in one report (docs/protocol.md)
REFUSED = (400, 413, 422)  # the server will never take this report as it is


def new_boot_id() -> str:
    return secrets.token_hex(8)


class SampleBuffer:
    """Samples waiting for the server, on disk, oldest first, at most `capacity`.

    When full the oldest sample is dropped (and counted): a vehicle that has
    been cut off for hours keeps its most recent track.

    A sample that can never be sent (it cannot be encoded as JSON, or the server
    refused it with a 400) is moved to the set-aside table with its reason, so it
    never blocks the samples behind it; it is kept there (the newest
    `set_aside_capacity`) for a person to look at, and the server is told of it.
    """

    def __init__(
        self, path: str = ":memory:", capacity: int = 200_000, set_aside_capacity: int = 10_000
    ) -> None:
        self.capacity = capacity
        self.set_aside_capacity = set_aside_capacity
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
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS set_aside ("
            " id INTEGER PRIMARY KEY AUTOINCREMENT, boot_id TEXT NOT NULL, seq INTEGER,"
            " body TEXT NOT NULL, reason TEXT NOT NULL, at REAL NOT NULL,"
            " told INTEGER NOT NULL DEFAULT 0)"
        )

    def put(self, boot_id: str, sample: dict[str, Any]) -> bool:
        """Keep the sample until it is sent; False if it can never be (set aside)."""
        try:
            body = json_text(sample)
        except (ValueError, TypeError):
            reason = why_not_json(sample)
            with self._lock:
                self._keep_aside(boot_id, sample.get("seq"), _as_text(sample), reason)
            log.error("sample %s set aside: %s", sample.get("seq"), reason)
            return False
        with self._lock:
            self._db.execute(
                "INSERT OR IGNORE INTO sample (boot_id, seq, body) VALUES (?, ?, ?)",
                (boot_id, sample["seq"], body),
            )
            self._trim()
        return True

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
        """The oldest samples of one boot (a report carries one boot_id). A row that
        cannot be read back (a damaged file) is set aside, not handed out."""
        with self._lock:
            first = self._db.execute("SELECT boot_id FROM sample ORDER BY id LIMIT 1").fetchone()
            if first is None:
                return None, [], []
            rows = self._db.execute(
                "SELECT id, body FROM sample WHERE boot_id = ? ORDER BY id LIMIT ?",
                (first[0], limit),
            ).fetchall()
        ids, samples = [], []
        for row_id, body in rows:
            try:
                samples.append(json.loads(body))
                ids.append(row_id)
            except ValueError as problem:
                self.set_aside([row_id], [f"unreadable in the buffer: {problem}"])
        return first[0], ids, samples

    def remove(self, ids: list[int]) -> None:
        if not ids:
            return
        with self._lock:
            self._db.executemany("DELETE FROM sample WHERE id = ?", [(i,) for i in ids])

    def set_aside(self, ids: list[int], reasons: list[str]) -> None:
        """Move these samples out of the queue, each with the reason it cannot be sent."""
        with self._lock:
            self._db.execute("BEGIN")
            for row_id, reason in zip(ids, reasons, strict=True):
                row = self._db.execute(
                    "SELECT boot_id, seq, body FROM sample WHERE id = ?", (row_id,)
                ).fetchone()
                if row is not None:
                    self._keep_aside(row[0], row[1], row[2], reason)
                    self._db.execute("DELETE FROM sample WHERE id = ?", (row_id,))
            self._db.execute("COMMIT")

    def _keep_aside(self, boot_id: str, seq: object, body: str, reason: str) -> None:
        self._db.execute(
            "INSERT INTO set_aside (boot_id, seq, body, reason, at) VALUES (?, ?, ?, ?, ?)",
            (boot_id, seq if type(seq) is int else None, body, reason[:500], time.time()),
        )
        self._db.execute(
            "DELETE FROM set_aside WHERE id <= (SELECT MAX(id) FROM set_aside) - ?",
            (self.set_aside_capacity,),
        )

    def set_aside_count(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM set_aside").fetchone()[0])

    def set_aside_samples(self) -> list[dict[str, Any]]:
        """What was set aside, oldest first: boot_id, seq, body (as kept), reason, at."""
        with self._lock:
            rows = self._db.execute(
                "SELECT boot_id, seq, body, reason, at FROM set_aside ORDER BY id"
            ).fetchall()
        names = ("boot_id", "seq", "body", "reason", "at")
        return [dict(zip(names, row, strict=True)) for row in rows]

    def untold(self, limit: int = MAX_NOTICES) -> tuple[list[int], list[dict[str, Any]]]:
        """Set-aside samples the server has not heard of yet, as report notices."""
        with self._lock:
            rows = self._db.execute(
                "SELECT id, boot_id, seq, reason FROM set_aside WHERE told = 0 ORDER BY id LIMIT ?",
                (limit,),
            ).fetchall()
        notices = [{"boot_id": boot, "seq": seq, "reason": reason} for _, boot, seq, reason in rows]
        return [row[0] for row in rows], notices

    def told(self, ids: list[int]) -> None:
        if ids:
            with self._lock:
                self._db.executemany(
                    "UPDATE set_aside SET told = 1 WHERE id = ?", [(i,) for i in ids]
                )

    def close(self) -> None:
        with self._lock:
            self._db.close()


def json_text(value: Any) -> str:
    """The JSON the buffer keeps: NaN or an infinity is a ValueError, as on the wire."""
    return json.dumps(value, allow_nan=False)


def why_not_json(value: Any, where: str = "") -> str:
    """Where a value that is not JSON sits in a sample, and what it is."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"{where or 'sample'}: {value!r} is not JSON (a finite number is)"
    if isinstance(value, dict):
        for key, child in value.items():
            if not isinstance(key, str):
                return f"{where or 'sample'}: a key {key!r} is not text"
            found = why_not_json(child, f"{where}.{key}" if where else key)
            if found:
                return found
        return ""
    if isinstance(value, list | tuple):
        for n, child in enumerate(value):
            found = why_not_json(child, f"{where}[{n}]")
            if found:
                return found
        return ""
    if value is None or isinstance(value, str | int | float):
        return ""
    return f"{where or 'sample'}: a {type(value).__name__} is not JSON"


def _as_text(sample: dict[str, Any]) -> str:
    """The sample as near to JSON as it goes, to keep on disk for a person to read."""
    return json.dumps(sample, default=repr)


@dataclass
class LinkStats:
    produced: int = 0
    posts_ok: int = 0
    posts_failed: int = 0
    set_aside: int = 0  # samples set aside by this run (the buffer keeps the total)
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
        self._batch_limit = MAX_BATCH  # halved to find a sample a refusal does not name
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
        if not self.buffer.put(self.boot_id, {**sample, "seq": seq}):
            self.stats.set_aside += 1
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
        if not jpeg:  # a camera with no picture yet (agents/ros/hardware.py)
            return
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
        boot_id, ids, samples = self.buffer.oldest_batch(self._batch_limit)
        with self._lock:
            statuses = list(self._status.values())
        told, notices = self.buffer.untold()
        body: dict[str, Any] = {
            "boot_id": boot_id or self.boot_id,
            "samples": samples,
            "task_status": statuses,
        }
        if self.m2m_endpoint:
            body["m2m"] = self.m2m_endpoint
        if notices:
            body["set_aside"] = notices
        try:
            raw = json_body(body)
        except (ValueError, TypeError):
            # A sample an older agent left in the buffer with a NaN in it, say: set it
            # aside, and the rest go at the next turn (at once).
            self._set_aside_unencodable(ids, samples)
            return
        answer = self._client.post(REPORT_PATH, raw, "application/json")
        if answer.status_code in REFUSED:
            self._refused(answer, ids, samples, statuses, told)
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
        self.buffer.told(told)
        self._batch_limit = min(MAX_BATCH, self._batch_limit * 2)
        self._forget_delivered(statuses)
        self._take_answer(body)

    def _set_aside_unencodable(self, ids: list[int], samples: list[dict[str, Any]]) -> None:
        bad = [(row_id, why_not_json(s)) for row_id, s in zip(ids, samples, strict=True)]
        bad = [(row_id, reason) for row_id, reason in bad if reason]
        if not bad:
            raise ValueError("the report cannot be encoded, yet every sample can")
        self._set_aside([row_id for row_id, _ in bad], [reason for _, reason in bad])

    def _set_aside(self, ids: list[int], reasons: list[str]) -> None:
        for reason in reasons:
            log.error("sample set aside: %s", reason)
        self.buffer.set_aside(ids, reasons)
        self.stats.set_aside += len(ids)
        self._batch_limit = MAX_BATCH

    def _refused(
        self,
        answer: HttpAnswer,
        ids: list[int],
        samples: list[dict[str, Any]],
        statuses: list[dict[str, Any]],
        told: list[int],
    ) -> None:
        """The server will never take this report as it is (nothing of it was stored):
        set aside the samples it names and stop sending the parts it names; a refusal
        that names neither (a body nested past the parser, a body too large) halves
        the batch until the sample that causes it is alone, and sets that one aside."""
        self.stats.posts_failed += 1
        self.stats.last_error = f"report refused ({answer.status_code}): {answer.text[:150]}"
        by_sample: dict[int, list[str]] = {}
        others: list[str] = []
        for problem in _problems(answer):
            index = problem.get("sample")
            where = f"{problem.get('field')}: {problem.get('message')}"
            if type(index) is int and 0 <= index < len(samples):
                by_sample.setdefault(index, []).append(where)
            else:
                others.append(str(problem.get("field")))
        if by_sample:
            self._set_aside([ids[n] for n in by_sample], ["; ".join(r) for r in by_sample.values()])
        if self._drop_refused_parts(others, ids, statuses, told) or by_sample:
            return
        if len(samples) > 1:
            self._batch_limit = max(1, len(samples) // 2)
        elif samples:
            self._set_aside(ids, [f"refused ({answer.status_code}): {answer.text[:300]}"])
        else:
            raise ServerRefused(self.stats.last_error)

    def _drop_refused_parts(
        self, fields: list[str], ids: list[int], statuses: list[dict[str, Any]], told: list[int]
    ) -> bool:
        """Stop sending what the refusal names besides samples; False if it named nothing
        the link can leave out."""
        dropped = False
        for name in fields:
            if name.startswith("task_status[") and name.endswith("]"):
                index = name[len("task_status[") : -1]
                if index.isdigit() and int(index) < len(statuses):
                    log.error("task status refused by the server: %s", statuses[int(index)])
                    self._forget(statuses[int(index)])
                    dropped = True
            elif name == "m2m" and self.m2m_endpoint:
                log.error("the server refused the m2m endpoint %s", self.m2m_endpoint)
                self.m2m_endpoint = None
                dropped = True
            elif name == "set_aside" and told:
                self.buffer.told(told)  # the notices are lost; the samples stay aside
                dropped = True
            elif name == "boot_id" and ids:
                self._set_aside(ids, ["the server refused the boot id"] * len(ids))
                dropped = True
        return dropped

    def _forget(self, entry: dict[str, Any]) -> None:
        with self._lock:
            key = (entry["task_id"], entry["revision"])
            if self._status.get(key) is entry:
                del self._status[key]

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


def _problems(answer: HttpAnswer) -> list[dict[str, Any]]:
    """The refusal's problems ({"sample", "field", "message"}), or [] if it has none."""
    try:
        problems = answer.json().get("problems")
    except (ValueError, AttributeError):
        return []
    return [p for p in problems if isinstance(p, dict)] if isinstance(problems, list) else []


class ServerRefused(Exception):
    """A 5xx or auth failure: keep the samples and try again later."""
