"""Stop latency: from the farmer's Stop request to the robot acting on it, reporting at 5 Hz.

The robot here is a minimal report loop that behaves like the agent's link: a
new report as soon as the previous answer has arrived, no sooner than 200 ms
after the previous one was sent, unless its doorbell rings (agents/doorbell.py):
then at once. It "acts" when an answer says stop=true. Measured twice: with the
doorbell, as the agent runs, and with report answers only (the doorbell off). The
charging station and the manned tractor report at 5 Hz beside it. Each round:
the farmer's Stop (POST /api/v1/tasks/ kind=stop, through the real server with
a session and CSRF token), then a Go to field that lifts it, and a random pause
so the Stop lands anywhere in the report period.
"""

from __future__ import annotations

import asyncio
import contextlib
import random
import time

import orjson

from bench.client import Connection
from bench.common import LIMITS, latency_summary, print_table
from bench.load import AgentRun, report_body, run_agent
from bench.stack import Server
from fleet.models import Field

ROUNDS, PERIOD_S = 100, 0.2  # 100, so that p99 is not simply the worst of a few


def run(ctx) -> dict:
    robot, others = ctx.demo["Alsvinn"], [ctx.demo["Arvaker"], ctx.demo["ACS"]]
    field_id = Field.objects.filter(farm__slug="apelsvoll").values_list("id", flat=True).first()
    rounds = max(5, round(ROUNDS * ctx.scale))
    server = ctx.server
    latencies, stop_requests = asyncio.run(
        _drive(ctx, server, robot, others, field_id, rounds, True)
    )
    polled, _ = asyncio.run(_drive(ctx, server, robot, others, field_id, rounds, False))
    figures = {
        "rounds": rounds,
        "report_period_s": PERIOD_S,
        "server_workers": server.workers,
        "latency": latency_summary(latencies),
        "stop_request": latency_summary(stop_requests),
        "reports_only": latency_summary(polled),
    }
    _show(ctx.config_name, figures)
    return figures


class Robot:
    """The report loop; `stopped_at` is when an answer first said stop=true."""

    def __init__(self, agent) -> None:
        self.run = AgentRun(agent)
        self.stop = False
        self.stopped_at: float | None = None
        self.lifted = asyncio.Event()
        self.rung = asyncio.Event()

    async def loop(self, url: str, until: float) -> None:
        host, port = url.removeprefix("http://").split(":")
        connection = await Connection(host, int(port)).open()
        try:
            while (sent_at := time.monotonic()) < until:
                body = report_body(self.run.boot_id, self.run.next_seq, 1)
                status, answer = await connection.request(
                    "POST", "/api/agent/v1/report", body, self.run.headers()
                )
                self.run.next_seq += 1
                if status == 200:
                    self._hear(orjson.loads(answer)["stop"])
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(
                        self.rung.wait(), max(0.0, sent_at + PERIOD_S - time.monotonic())
                    )
                self.rung.clear()
        finally:
            await connection.close()

    async def doorbell(self, url: str) -> None:
        """The agent's doorbell: a changed command revision rings the report loop."""
        host, port = url.removeprefix("http://").split(":")
        connection = await Connection(host, int(port)).open()
        known = None
        try:
            while True:
                status, answer = await connection.request(
                    "POST",
                    "/api/agent/v1/wait",
                    orjson.dumps({"revision": known}),
                    self.run.headers(),
                )
                if status != 200:
                    raise RuntimeError(f"the doorbell answered {status}: {answer[:200]!r}")
                revision = orjson.loads(answer)["revision"]
                if revision != known:
                    known = revision
                    self.rung.set()
        finally:
            await connection.close()

    def _hear(self, stop: bool) -> None:
        if stop and not self.stop:
            self.stopped_at = time.monotonic()
        if not stop:
            self.lifted.set()
        self.stop = stop


async def _drive(
    ctx, server: Server, robot_agent, others, field_id: int, rounds: int, doorbell: bool
):
    robot = Robot(robot_agent)
    until = time.monotonic() + rounds * 2.0 + 30
    loops = [asyncio.create_task(robot.loop(server.url, until))]
    if doorbell:
        loops.append(asyncio.create_task(robot.doorbell(server.url)))
    loops += [
        asyncio.create_task(
            run_agent(
                AgentRun(a),
                server.url,
                batch=1,
                until=until,
                measure_from=until,
                interval_s=PERIOD_S,
            )
        )
        for a in others
    ]
    farmer = Connection("127.0.0.1", server.port)
    headers = ctx.farmer.headers() | {"Content-Type": "application/json"}
    latencies, requests = [], []
    try:
        await asyncio.sleep(1.0)
        for _ in range(rounds):
            await asyncio.sleep(random.uniform(0.3, 0.3 + PERIOD_S))
            latency, request = await _one_stop(robot, farmer, headers, robot_agent.vehicle_id)
            latencies.append(latency)
            requests.append(request)
            await _lift(robot, farmer, headers, robot_agent.vehicle_id, field_id)
        if doorbell and loops[1].done():
            loops[1].result()  # the doorbell failed: say why rather than measure without it
    finally:
        for task in loops:
            task.cancel()
        await asyncio.gather(*loops, return_exceptions=True)
        await farmer.close()
    return latencies, requests


async def _one_stop(robot: Robot, farmer: Connection, headers: dict, vehicle_id: int):
    robot.stopped_at = None
    asked_at = time.monotonic()
    status, answer = await farmer.request(
        "POST", "/api/v1/tasks/", orjson.dumps({"vehicle": vehicle_id, "kind": "stop"}), headers
    )
    answered_at = time.monotonic()
    if status != 200:
        raise RuntimeError(f"Stop answered {status}: {answer[:200]!r}")
    async with asyncio.timeout(10):
        while robot.stopped_at is None:
            await asyncio.sleep(0.002)
    return robot.stopped_at - asked_at, answered_at - asked_at


async def _lift(
    robot: Robot, farmer: Connection, headers: dict, vehicle_id: int, field_id: int
) -> None:
    """Another command lifts the Stop (the protocol's rule); wait until the robot hears it."""
    robot.lifted.clear()
    body = orjson.dumps(
        {"vehicle": vehicle_id, "kind": "go_to_field", "params": {"field_id": field_id}}
    )
    status, answer = await farmer.request("POST", "/api/v1/tasks/", body, headers)
    if status != 201:
        raise RuntimeError(f"Go to field answered {status}: {answer[:200]!r}")
    async with asyncio.timeout(10):
        await robot.lifted.wait()


def _show(config: str, f: dict) -> None:
    lat, req, polled = f["latency"], f["stop_request"], f["reports_only"]
    rows = [
        ("stop latency", "p50 ms", "p99 ms", "max ms", "limit"),
        (
            "Stop request -> robot hears stop",
            lat["p50_ms"],
            lat["p99_ms"],
            lat["max_ms"],
            LIMITS["stop_latency_ms"],
        ),
        ("of which the Stop request itself", req["p50_ms"], req["p99_ms"], req["max_ms"], ""),
        (
            "the same, report answers only (no doorbell)",
            polled["p50_ms"],
            polled["p99_ms"],
            polled["max_ms"],
            LIMITS["stop_latency_ms"],
        ),
    ]
    print_table(
        f"Stop latency ({config}): {f['rounds']} Stops, robot reporting every "
        f"{f['report_period_s'] * 1000:.0f} ms",
        rows,
    )
