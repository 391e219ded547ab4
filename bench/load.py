"""Simulated agents: reports built cheaply, sent one at a time per vehicle over keep-alive.

An agent sends its next report when the previous answer has arrived (as the
real link does), optionally no sooner than `interval_s` after the previous send
(5 Hz: 0.2 s). Each agent is one vehicle with its own key and boot id.
"""

from __future__ import annotations

import asyncio
import secrets
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from urllib.parse import urlsplit

import orjson

from bench.client import Connection

REPORT_PATH = "/api/agent/v1/report"
FARM_LAT, FARM_LON = 60.8707, 10.6108


def iso(moment: datetime) -> str:
    return moment.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def sample(seq: int, moment: datetime, vehicle_index: int = 0) -> dict:
    # A slow drift inside the farm; `speed` carries seq/1000 so the live benchmark
    # can tell which report a map message shows (speed must stay under 50 m/s).
    return {
        "seq": seq,
        "t": iso(moment),
        "lat": FARM_LAT + vehicle_index * 1e-5 + seq * 1e-7,
        "lon": FARM_LON + seq * 1e-7,
        "heading": (seq * 7) % 360,
        "speed": seq / 1000,
        "battery": 80.0,
        "state": "driving",
    }


def report_body(boot_id: str, first_seq: int, count: int, vehicle_index: int = 0) -> bytes:
    """`count` samples, seq first_seq.., the newest stamped now and each 0.1 s before it."""
    now = datetime.now(UTC)
    samples = [
        sample(first_seq + n, now - timedelta(seconds=0.1 * (count - 1 - n)), vehicle_index)
        for n in range(count)
    ]
    return orjson.dumps({"boot_id": boot_id, "samples": samples, "task_status": []})


@dataclass
class Agent:
    """A vehicle's id, name and key, as provisioned."""

    vehicle_id: int
    name: str
    key: str


@dataclass
class AgentRun:
    """What one simulated agent sent and heard."""

    agent: Agent
    boot_id: str = field(default_factory=lambda: secrets.token_hex(8))
    next_seq: int = 0
    accepted: int = 0  # samples in reports answered 200
    refused: int = 0  # samples in reports answered otherwise
    errors: dict[int, int] = field(default_factory=dict)
    latencies: list[float] = field(default_factory=list)
    acked_mismatch: int = 0

    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.agent.key}", "Content-Type": "application/json"}


async def run_agent(
    run: AgentRun,
    url: str,
    *,
    batch: int,
    until: float,
    measure_from: float,
    interval_s: float = 0.0,
    path: str = REPORT_PATH,
    index: int = 0,
    on_send=None,
) -> None:
    """Report until `until` (monotonic); latencies count only after `measure_from`."""
    where = urlsplit(url)
    connection = await Connection(where.hostname, where.port).open()
    headers = run.headers()
    try:
        while (sent_at := time.monotonic()) < until:
            body = report_body(run.boot_id, run.next_seq, batch, index)
            if on_send is not None:
                on_send(run, sent_at)
            status, answer = await connection.request("POST", path, body, headers)
            done = time.monotonic()
            _count(run, status, answer, batch, path)
            run.next_seq += batch
            # Only answers that accepted the report count towards rates and latencies.
            if sent_at >= measure_from and status == 200:
                run.latencies.append(done - sent_at)
            if interval_s:
                await asyncio.sleep(max(0.0, sent_at + interval_s - time.monotonic()))
    finally:
        await connection.close()


def _count(run: AgentRun, status: int, answer: bytes, batch: int, path: str) -> None:
    if status != 200:
        run.refused += batch
        run.errors[status] = run.errors.get(status, 0) + 1
        return
    run.accepted += batch
    if path == REPORT_PATH and orjson.loads(answer)["acked_seq"] != run.next_seq + batch - 1:
        run.acked_mismatch += 1


def spread(runs: list[AgentRun]) -> dict:
    """Totals over all agents."""
    errors: dict[str, int] = {}
    for run in runs:
        for status, n in run.errors.items():
            errors[str(status)] = errors.get(str(status), 0) + n
    return {
        "accepted_samples": sum(r.accepted for r in runs),
        "refused_samples": sum(r.refused for r in runs),
        "acked_mismatch": sum(r.acked_mismatch for r in runs),
        "errors": errors,
    }
