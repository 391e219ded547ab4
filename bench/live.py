"""Live latency: 100 vehicles reporting at 5 Hz, 20 dashboards on the farm's websocket.

A report's send time is kept by (vehicle, seq); the sample's `speed` carries
seq/1000, so the map message that shows it names the report. For every
dashboard and vehicle a report is delivered (its message arrived), coalesced
(it never arrived but a newer one of that vehicle did: newest wins), or
dropped (neither: the dashboard was left showing an older state).
"""

from __future__ import annotations

import asyncio
import os
import random
import time
from collections import defaultdict

import orjson
import psutil
from websockets.asyncio.client import connect

from bench.common import LIMITS, latency_summary, print_table
from bench.load import AgentRun, run_agent, spread
from bench.provision import FARM_SLUG, bench_vehicles
from bench.stack import ProcessMeter, Server

# BENCH_LIVE_FLEET="1000,1,50": a bigger fleet (vehicles, reports a second each,
# dashboards), measured without the 20-vehicle run.
_FLEET = os.environ.get("BENCH_LIVE_FLEET", "")
VEHICLES, RATE_HZ, DASHBOARDS = (
    (int(_FLEET.split(",")[0]), float(_FLEET.split(",")[1]), int(_FLEET.split(",")[2]))
    if _FLEET
    else (100, 5.0, 20)
)
LIGHT_VEHICLES = 20
DRAIN_S = 1.5  # after the last report, for the last messages to arrive
# Every vehicle's first reports after the server started cost more (its key looked
# up, the vehicle coming online and its event): 100 of them in the same 0.2 s were
# the p99 on their own. They are measured apart, as a cold start.
WARMUP_S = 2.0


def run(ctx, seconds: float = 15.0) -> dict:
    agents = bench_vehicles("Live", VEHICLES)
    seconds = max(5.0, seconds * ctx.scale)
    figures = {
        "vehicles": VEHICLES,
        "dashboards": DASHBOARDS,
        "rate_hz": RATE_HZ,
        "seconds": seconds,
    }
    figures |= {"server_workers": ctx.server.workers}
    figures |= _measure(ctx, ctx.server, agents, seconds)
    if not _FLEET:
        figures["twenty_vehicles"] = _light(ctx, ctx.server, agents, seconds)
    # The embedded stack is one process: its in-memory channel layer lives inside
    # it, and `python -m fleet.server` refuses --workers there (docs/deployment.md).
    _show(ctx.config_name, figures)
    return figures


def _light(ctx, server: Server, agents, seconds: float) -> dict:
    """The same 20 dashboards with a fifth of the vehicles, a rate the report path
    keeps up with here: the live path's own latency, apart from ingest queueing."""
    return _measure(ctx, server, agents[:LIGHT_VEHICLES], seconds) | {"workers": server.workers}


def _measure(ctx, server: Server, agents, seconds: float) -> dict:
    sent: dict[tuple[int, int], float] = {}
    runs = [AgentRun(agent) for agent in agents]
    meter = ProcessMeter(server.processes())
    # The load generator (the agents and the dashboards) is Python, in this process:
    # near a whole core it would delay what it measures.
    began_cpu, began = time.process_time(), time.monotonic()
    psutil.cpu_percent()
    dashboards, measure_from = asyncio.run(_drive(server, ctx.farmer, runs, sent, seconds, meter))
    generator_cpu = 100 * (time.process_time() - began_cpu) / (time.monotonic() - began)
    machine_busy = psutil.cpu_percent()  # of all cores: the database and Redis are here too
    measured = sum(1 for at in sent.values() if at >= measure_from)
    return _account(runs, sent, dashboards, measure_from) | {
        "server": meter.result(),
        "load_generator_cpu_pct": round(generator_cpu, 1),
        "machine_busy_pct": machine_busy,
        "reports": spread(runs),
        # Offered: vehicles x rate. Fewer means the server answered too slowly for it.
        "reports_per_s": round(measured / seconds, 1),
    }


async def _drive(server, farmer, runs, sent, seconds, meter) -> tuple[list[dict], float]:
    heard = [defaultdict(dict) for _ in range(DASHBOARDS)]
    stop = asyncio.Event()
    listeners = [
        asyncio.create_task(_dashboard(server, farmer, heard[n], stop)) for n in range(DASHBOARDS)
    ]
    await asyncio.sleep(2.0)  # every dashboard connected and past its snapshot

    def on_send(run: AgentRun, at: float) -> None:
        sent[(run.agent.vehicle_id, run.next_seq)] = at

    measure_from = time.monotonic() + WARMUP_S
    until = measure_from + seconds
    sampler = asyncio.create_task(_sample(meter, stop))
    async with asyncio.timeout(WARMUP_S + seconds + 60):
        await asyncio.gather(
            *(
                _staggered(r, server.url, measure_from, until, n, on_send)
                for n, r in enumerate(runs)
            )
        )
    await asyncio.sleep(DRAIN_S)
    stop.set()
    await asyncio.gather(*listeners, sampler, return_exceptions=True)
    return heard, measure_from


async def _staggered(
    run: AgentRun, url: str, measure_from: float, until: float, index: int, on_send
) -> None:
    # Real vehicles do not report in lockstep: spread the first reports over one period.
    await asyncio.sleep(random.random() / RATE_HZ)
    await run_agent(
        run,
        url,
        batch=1,
        until=until,
        measure_from=measure_from,
        interval_s=1 / RATE_HZ,
        index=index,
        on_send=on_send,
    )


async def _sample(meter: ProcessMeter, stop: asyncio.Event) -> None:
    while not stop.is_set():
        meter.sample()
        await asyncio.sleep(1.0)


async def _dashboard(server, farmer, heard: dict, stop: asyncio.Event) -> None:
    """One browser: every vehicle message's arrival time by (vehicle, seq)."""
    uri = f"ws://127.0.0.1:{server.port}/ws/farms/{FARM_SLUG}/live/"
    headers = {"Cookie": f"sessionid={farmer.session}"}
    async with connect(
        uri, additional_headers=headers, origin=server.url, max_queue=None, compression=None
    ) as socket:
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(socket.recv(), timeout=0.5)
            except TimeoutError:
                continue
            arrived = time.monotonic()
            frame = orjson.loads(raw)
            for message in frame["messages"] if frame.get("type") == "batch" else [frame]:
                if message.get("type") == "vehicle" and message.get("speed") is not None:
                    heard[message["id"]][round(message["speed"] * 1000)] = arrived


def _account(runs: list[AgentRun], sent: dict, dashboards: list[dict], measure_from: float) -> dict:
    """Every report's fate on every dashboard; latencies of the warm-up kept apart."""
    by_vehicle: dict[int, list[int]] = defaultdict(list)
    for vehicle_id, seq in sent:
        by_vehicle[vehicle_id].append(seq)
    latencies, warmup, delivered, coalesced, dropped = [], [], 0, 0, 0
    for heard in dashboards:
        for vehicle_id, seqs in by_vehicle.items():
            arrivals = heard.get(vehicle_id, {})
            newest_heard = max(arrivals, default=-1)
            for seq in seqs:
                if seq in arrivals:
                    delivered += 1
                    at = sent[(vehicle_id, seq)]
                    (latencies if at >= measure_from else warmup).append(arrivals[seq] - at)
                elif seq < newest_heard:
                    coalesced += 1
                else:
                    dropped += 1
    return {
        "reports_sent": len(sent),
        "expected_messages": len(sent) * len(dashboards),
        "delivered": delivered,
        "coalesced": coalesced,
        "dropped": dropped,
        "latency": latency_summary(latencies),
        "warmup_s": WARMUP_S,
        "warmup_latency": latency_summary(warmup),
        "report_latency": latency_summary([x for r in runs for x in r.latencies]),
    }


def _show(config: str, f: dict) -> None:
    rows = [
        (
            "live map",
            "workers",
            "reports/s",
            "report p50 ms",
            "p50 ms",
            "p99 ms",
            "max ms",
            "cold start p99 ms",
            "delivered",
            "coalesced",
            "dropped",
            "server CPU %",
            "RSS MB",
            "load generator CPU %",
            "machine busy %",
            "limit",
        )
    ]
    light = f.get("twenty_vehicles", {})
    for label, part, workers in (
        (f"{f['vehicles']} vehicles", f, f["server_workers"]),
        ("20 vehicles", light, light.get("workers")),
    ):
        if not part:
            continue
        lat, server = part["latency"], part["server"]
        rows.append(
            (
                label,
                workers,
                part["reports_per_s"],
                part["report_latency"]["p50_ms"],
                lat["p50_ms"],
                lat["p99_ms"],
                lat["max_ms"],
                part["warmup_latency"]["p99_ms"],
                part["delivered"],
                part["coalesced"],
                part["dropped"],
                server["cpu_pct_of_one_core"],
                server["rss_max_mb"],
                part.get("load_generator_cpu_pct", ""),
                part.get("machine_busy_pct", ""),
                f"p99 {LIMITS['big_fleet_live_p99_ms' if _FLEET else 'live_p99_ms']}",
            )
        )
    print_table(
        f"Live latency ({config}): {f['vehicles']} vehicles x {f['rate_hz']:g} Hz, "
        f"{f['dashboards']} dashboards, report send -> browser message",
        rows,
    )
