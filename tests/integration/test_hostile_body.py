"""An anonymous 400 MB form POST against the real server, `python -m fleet.server`.

Daphne parsed such a body whole before the application saw it: 100 MB took the
server from 437 MB to 1.7 GB, 400 MB stopped it answering (issue 16). Now the
body limit answers 413 from the headers, or just past the limit when the body
comes chunked without a length, while three agents go on reporting beside it.
The memory and the time are printed; the memory bound and the 413 are asserted.
"""

from __future__ import annotations

import threading
import time
import uuid
from datetime import UTC, datetime

import httpx
import psutil
import pytest

from bench.servers import HostileClient
from tests.integration.conftest import wait_until

pytestmark = pytest.mark.integration

BODY_MB = 400
MEMORY_BOUND_MB = 50.0


class Reporting:
    """Three vehicles reporting at 5 Hz in threads; each answer's time and status kept."""

    def __init__(self, url: str, keys: list[str]) -> None:
        self.url, self.keys = url, keys
        self.answers: list[tuple[float, int, float]] = []  # sent at, status, seconds
        self.stop = threading.Event()
        self.threads = [threading.Thread(target=self._run, args=(key,)) for key in keys]

    def __enter__(self) -> Reporting:
        for thread in self.threads:
            thread.start()
        return self

    def __exit__(self, *_exc) -> None:
        self.stop.set()
        for thread in self.threads:
            thread.join(timeout=20)

    def _run(self, key: str) -> None:
        boot, seq = uuid.uuid4().hex[:16], 0
        sample = {"lat": 60.8707, "lon": 10.6108, "heading": 0.0, "speed": 0.0, "battery": 80.0}
        with httpx.Client(base_url=self.url, timeout=10) as client:
            while not self.stop.is_set():
                seq += 1
                body = {"boot_id": boot, "samples": [{"seq": seq, "t": now_iso(), **sample}]}
                sent = time.monotonic()
                try:
                    answer = client.post(
                        "/api/agent/v1/report",
                        json=body,
                        headers={"Authorization": f"Bearer {key}"},
                    )
                    status = answer.status_code
                except httpx.HTTPError:
                    status = 0
                self.answers.append((sent, status, time.monotonic() - sent))
                self.stop.wait(0.2)

    def between(self, start: float, end: float) -> list[tuple[float, int, float]]:
        return [a for a in self.answers if start <= a[0] <= end]


def now_iso() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def rss_mb(pid: int) -> float:
    return psutil.Process(pid).memory_info().rss / 2**20


def p99_ms(answers: list[tuple[float, int, float]]) -> float:
    seconds = sorted(a[2] for a in answers)
    return round(1000 * seconds[min(len(seconds) - 1, int(0.99 * len(seconds)))], 1)


@pytest.mark.parametrize(
    "kind, chunked",
    [("urlencoded", False), ("multipart", False), ("urlencoded", True)],
    ids=["urlencoded-with-length", "multipart-with-length", "urlencoded-chunked"],
)
def test_a_400_mb_form_post_is_refused_at_once_and_costs_the_server_no_memory(
    fleet_server, kind, chunked
):
    pid = fleet_server.process.pid
    keys = [fleet_server.keys[name] for name in ("Alsvinn", "Arvaker", "ACS")]
    with Reporting(fleet_server.url, keys) as agents:
        wait_until(lambda: len(agents.answers) >= 15, 30, "the agents' first reports")
        before_mb = peak_mb = rss_mb(pid)
        probe = HostileClient(fleet_server.port, kind, chunked, BODY_MB)
        started = time.monotonic()
        probe.start()
        deadline = started + 30  # a guard against hanging, not the claim
        while probe.status is None and time.monotonic() < deadline:
            peak_mb = max(peak_mb, rss_mb(pid))
            time.sleep(0.01)
        answered_s = time.monotonic() - started
        # A second more: a server still taking the body in would grow on.
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            peak_mb = max(peak_mb, rss_mb(pid))
            time.sleep(0.01)
        sent_mb = probe.sent / 2**20
        probe.close()
        ended = time.monotonic()
        wait_until(lambda: agents.between(ended, ended + 10), 30, "reports after the probe")
    during = agents.between(started, ended)
    before = agents.between(0, started)
    print(
        f"\n{kind}{' chunked' if chunked else ''}: answer {probe.status} after "
        f"{answered_s:.3f} s, {sent_mb:.1f} MB of {BODY_MB} sent; server RSS "
        f"{before_mb:.0f} MB, grew {peak_mb - before_mb:.1f} MB; agents p99 "
        f"{p99_ms(before)} ms before, {p99_ms(during)} ms during ({len(during)} reports)"
    )
    assert probe.status == "413"
    assert peak_mb - before_mb < MEMORY_BOUND_MB
    assert during and all(status == 200 for _, status, _ in during)
