"""The agent's side of the doorbell (docs/protocol.md, "The doorbell").

One request is kept open to the server: POST /api/agent/v1/wait with the
command revision last heard. The server answers when the farmer gives this
vehicle a command (or after 20 s with nothing new), and a changed revision
rings the link, which sends its next report at once: the command comes in that
report's answer, as every command does. So a Stop is heard within a report's
round trip instead of up to one report period (200 ms at 5 Hz) later, and a
doorbell that fails costs only that: the reports still bring every command.
"""

from __future__ import annotations

import http.client
import logging
import threading
import time
from collections.abc import Callable

from agents.http_session import Backoff, HttpSession, json_body
from agents.protocol import WAIT_PATH

log = logging.getLogger(__name__)

SERVER_WAIT_S = 20.0  # the server answers within this; the request may take longer
MIN_WAIT_S = 1.0  # an unchanged answer sooner than this is never asked again at once
NO_DOORBELL_S = 600.0  # after a 404 (an older server, or a proxy mid-deploy): ask again


class Doorbell:
    def __init__(self, server_url: str, key: str, on_ring: Callable[[], None]) -> None:
        self._client = HttpSession(
            server_url, {"Authorization": f"Bearer {key}"}, timeout_s=SERVER_WAIT_S + 10.0
        )
        self._on_ring = on_ring
        self._known: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="doorbell", daemon=True)
        self.backoff = Backoff(first_s=1.0, max_s=30.0)
        self.rings = 0
        self.serving = True  # False once the server turned out to have no doorbell

    def start(self) -> Doorbell:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._client.abort()  # the thread may sit in a 20 s wait; end it now

    def join(self, timeout_s: float) -> None:
        if self._thread.is_alive():
            self._thread.join(timeout=timeout_s)

    def _run(self) -> None:
        while not self._stop.is_set():
            delay = self._wait_once()
            if delay:
                self._stop.wait(delay)

    def _wait_once(self) -> float:
        """One wait; how long to pause before the next (a back-off when it failed)."""
        asked_at = time.monotonic()
        try:
            answer = self._client.post(
                WAIT_PATH, json_body({"revision": self._known}), "application/json"
            )
            if answer.status_code == 404:
                if self.serving:
                    log.info("the server has no doorbell; commands come with report answers")
                self.serving = False
                return NO_DOORBELL_S
            if answer.status_code != 200:
                raise ValueError(f"the doorbell answered {answer.status_code}")
            revision = int(answer.json()["revision"])
        except (OSError, http.client.HTTPException, ValueError, KeyError, TypeError) as exc:
            if not self._stop.is_set():
                log.info("doorbell: %s", exc)
            return self.backoff.fail()
        self.backoff.reset()
        self.serving = True
        if revision != self._known:
            # Also on the first answer: a command may have come since the last report.
            self._known = revision
            self.rings += 1
            self._on_ring()
            return 0.0
        # Unchanged and quick: a server (or a second agent on the same key) that
        # answers at once must not be asked in a tight loop.
        return max(0.0, MIN_WAIT_S - (time.monotonic() - asked_at))
