"""Ingest: agents posting single-sample reports and 50-sample batches, against two limits.

In the same run, on the same machine: the same server stack answering a trivial
view (what the framework alone costs) and raw inserts of the same rows into the
same database (what storage alone costs). Our figures are printed as a share of
each. Afterwards every agent's samples are counted in the database: nothing
lost, nothing stored twice.
"""

from __future__ import annotations

import asyncio
import os
import secrets
import time
from datetime import UTC, datetime, timedelta

from django.db import connection, transaction
from django.db.models import Count, Max

from bench.common import LIMITS, latency_summary, print_table
from bench.load import AgentRun, run_agent, sample, spread
from bench.provision import bench_vehicles
from bench.stack import ProcessMeter
from vehicles.models import TelemetrySample

SINGLE_AGENTS, BATCH = 64, 50
BATCH_AGENTS = int(os.environ.get("BENCH_BATCH_AGENTS", "16"))
WARMUP_S = 2.0


def run(ctx, seconds: float = 12.0) -> dict:
    seconds = max(3.0, seconds * ctx.scale)
    agents = bench_vehicles("Ingest", SINGLE_AGENTS)
    trivial = _phase(ctx, agents, batch=1, seconds=seconds * 0.6, path="/bench/noop")
    single = _phase(ctx, agents, batch=1, seconds=seconds)
    batched = _phase(ctx, agents[:BATCH_AGENTS], batch=BATCH, seconds=seconds)
    raw_single = _raw_inserts(agents[0].vehicle_id, rows_per_commit=1, seconds=seconds / 3)
    raw_batched = _raw_inserts(agents[0].vehicle_id, rows_per_commit=BATCH, seconds=seconds / 3)
    parts = _cpu_per_report(agents[1])
    figures = {
        "trivial_view": trivial,
        "single": single,
        "batch_50": batched,
        "raw_inserts_1_per_commit": raw_single,
        "raw_inserts_50_per_commit": raw_batched,
        "cpu_ms_per_single_report_in_process": parts,
        "ratios": {
            "single_reports_vs_trivial_view": _ratio(
                single["requests_per_s"], trivial["requests_per_s"]
            ),
            "single_samples_vs_raw_inserts": _ratio(
                single["samples_per_s"], raw_single["rows_per_s"]
            ),
            "batch_requests_vs_trivial_view": _ratio(
                batched["requests_per_s"], trivial["requests_per_s"]
            ),
            "batch_samples_vs_raw_inserts": _ratio(
                batched["samples_per_s"], raw_batched["rows_per_s"]
            ),
        },
    }
    _show(ctx.config_name, figures)
    return figures


def _ratio(ours: float, limit: float) -> float | None:
    return round(ours / limit, 3) if limit else None


def _phase(ctx, agents, *, batch: int, seconds: float, path: str | None = None) -> dict:
    runs = [AgentRun(agent) for agent in agents]
    meter = ProcessMeter(ctx.server.processes())
    cpu_before, started = time.process_time(), time.monotonic()
    asyncio.run(_drive(ctx.server.url, runs, batch, seconds, path))
    wall = time.monotonic() - started - WARMUP_S
    measured = [latency for r in runs for latency in r.latencies]
    figures = {
        "agents": len(runs),
        "samples_per_report": batch,
        "seconds": round(wall, 1),
        "requests_per_s": round(len(measured) / wall, 1),
        "samples_per_s": round(len(measured) * batch / wall, 1),
        "latency": latency_summary(measured),
        "server": meter.result(),
        "load_generator_cpu_pct": round(
            100 * (time.process_time() - cpu_before) / (wall + WARMUP_S), 1
        ),
        **spread(runs),
    }
    if path is None:
        figures["stored"] = _count_stored(runs)
    return figures


async def _drive(
    url: str, runs: list[AgentRun], batch: int, seconds: float, path: str | None
) -> None:
    measure_from = time.monotonic() + WARMUP_S
    until = measure_from + seconds
    extra = {"path": path} if path else {}
    async with asyncio.timeout(seconds + WARMUP_S + 120):
        await asyncio.gather(
            *(
                run_agent(
                    r, url, batch=batch, until=until, measure_from=measure_from, index=n, **extra
                )
                for n, r in enumerate(runs)
            )
        )


def _count_stored(runs: list[AgentRun]) -> dict:
    """Samples in the database per agent's boot, against what the agents were told was stored."""
    by_boot = {
        row["boot_id"]: row
        for row in TelemetrySample.objects.filter(boot_id__in=[r.boot_id for r in runs])
        .values("vehicle_id", "boot_id")
        .annotate(rows=Count("id"), seqs=Count("seq", distinct=True), top=Max("seq"))
    }
    lost = duplicated = unexpected = 0
    for run in runs:
        row = by_boot.get(run.boot_id, {"rows": 0, "seqs": 0, "top": None})
        lost += max(0, run.accepted - row["seqs"])
        duplicated += row["rows"] - row["seqs"]
        # Stored although the answer was not 200 would break "a batch is atomic".
        unexpected += max(0, row["seqs"] - run.accepted)
    return {
        "rows_in_database": sum(r["rows"] for r in by_boot.values()),
        "lost": lost,
        "duplicated": duplicated,
        "stored_without_200": unexpected,
    }


def _raw_inserts(vehicle_id: int, rows_per_commit: int, seconds: float) -> dict:
    """The same rows through the same database, one transaction per report, no framework."""
    boot_id, seq, commits = secrets.token_hex(8), 0, 0
    sql = (
        "INSERT INTO vehicles_telemetrysample (vehicle_id, boot_id, seq, t, lat, lon, "
        "heading, speed, battery, state, extras) VALUES (%s, %s, %s, %s, %s, %s, %s, %s, "
        "%s, %s, NULL)"
    )
    adapt = connection.ops.adapt_datetimefield_value
    started = time.monotonic()
    until = started + seconds
    while time.monotonic() < until:
        now = datetime.now(UTC)
        rows = []
        for n in range(rows_per_commit):
            s = sample(seq + n, now - timedelta(seconds=0.1 * (rows_per_commit - 1 - n)))
            rows.append(
                (
                    vehicle_id,
                    boot_id,
                    s["seq"],
                    adapt(now),
                    s["lat"],
                    s["lon"],
                    s["heading"],
                    s["speed"],
                    s["battery"],
                    s["state"],
                )
            )
        with transaction.atomic(), connection.cursor() as cursor:
            cursor.executemany(sql, rows)
        seq += rows_per_commit
        commits += 1
    wall = time.monotonic() - started
    return {
        "rows_per_commit": rows_per_commit,
        "commits_per_s": round(commits / wall, 1),
        "rows_per_s": round(seq / wall, 1),
        "connections": 1,
    }


def _cpu_per_report(agent, reports: int = 300) -> dict:
    """CPU of the report path's own parts, called in this process without HTTP: the profile.

    The live message is left out (fleet.live._send patched to nothing): from a
    plain thread it would start an event loop per call, which the server does not.
    """
    from unittest import mock

    import orjson
    from django.conf import settings
    from django.utils import timezone

    from bench.load import report_body
    from vehicles.agent.store import ingest_for_key
    from vehicles.agent.validate import Limits, read_report

    limits = Limits(
        settings.MAX_SAMPLES_PER_REPORT, settings.MAX_SAMPLE_AGE_DAYS, settings.MAX_SAMPLE_FUTURE_S
    )
    boot_id = secrets.token_hex(8)
    bodies = [report_body(boot_id, seq, 1) for seq in range(reports)]
    parts = {}
    with mock.patch("fleet.live._send"):
        began = time.process_time()
        parsed = [read_report(orjson.loads(body), limits, timezone.now()) for body in bodies]
        parts["parse_and_validate"] = time.process_time() - began
        began = time.process_time()
        for report in parsed:
            ingest_for_key(agent.key, report)
        parts["key_lookup_and_ingest"] = time.process_time() - began
    return {name: round(1000 * cpu / reports, 3) for name, cpu in parts.items()}


def _show(config: str, f: dict) -> None:
    def row(name, phase, per_s_key, limit=""):
        lat = phase["latency"]
        return (
            name,
            f"{phase[per_s_key]:,.0f}",
            f"{lat['p50_ms']}",
            f"{lat['p99_ms']}",
            f"{phase['server']['cpu_pct_of_one_core']}",
            limit,
        )

    rows = [
        ("ingest", "per s", "p50 ms", "p99 ms", "server CPU %", "limit"),
        row("trivial view, requests", f["trivial_view"], "requests_per_s"),
        row("single-sample reports", f["single"], "requests_per_s", LIMITS["single_reports_per_s"]),
        row(
            "batches of 50, samples", f["batch_50"], "samples_per_s", LIMITS["batch_samples_per_s"]
        ),
        (
            "raw inserts, 1 row/commit",
            f"{f['raw_inserts_1_per_commit']['rows_per_s']:,.0f}",
            "",
            "",
            "",
            "",
        ),
        (
            "raw inserts, 50 rows/commit",
            f"{f['raw_inserts_50_per_commit']['rows_per_s']:,.0f}",
            "",
            "",
            "",
            "",
        ),
    ]
    for name, ms in f["cpu_ms_per_single_report_in_process"].items():
        rows.append(
            (f"CPU ms per report: {name.replace('_', ' ')}", f"{ms}", "", "", "", "in process")
        )
    for name, value in f["ratios"].items():
        rows.append((name.replace("_", " "), f"{value}", "", "", "", "ratio"))
    for phase in ("single", "batch_50"):
        stored = f[phase]["stored"]
        rows.append(
            (
                f"{phase}: lost / duplicated",
                f"{stored['lost']} / {stored['duplicated']}",
                "",
                "",
                "",
                "counted in the database",
            )
        )
    print_table(f"Ingest ({config})", rows)
