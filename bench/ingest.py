"""Ingest: one-sample reports and 50-sample batches, each figure against three yardsticks.

wrk (bench/wrk.py: 2 threads, 32 connections, beside the server) posts the
reports to the server as deployed (`python -m fleet.server`, the configuration's
workers). In the same run, on the same machine, the yardsticks:

- the server alone: the same server and options answering from a raw ASGI app
  (bench/raw_server.py), the same bodies posted;
- Django: a bare Django view behind the same server, middleware and URL resolver
  (bench/urls.py), the same bodies posted;
- the storage: raw inserts of the same rows into the same database and table
  through the DB-API connection, one row a commit and 50 rows a commit.

Each of our figures is printed as a ratio of each yardstick. Afterwards the
samples of every wrk boot are counted in the database: nothing lost, nothing
stored twice. Last, the CPU of the report path's parts, called in process.
"""

from __future__ import annotations

import secrets
import time
from datetime import UTC, datetime, timedelta

from django.db import connection, transaction
from django.db.models import Count

from bench import wrk
from bench.common import LIMITS, print_table
from bench.load import sample
from bench.provision import bench_vehicles
from bench.stack import ProcessMeter, Server
from vehicles.models import TelemetrySample

VEHICLES, BATCH = 64, 50
WARMUP_S = 2.0


def run(ctx, seconds: float = 10.0) -> dict:
    seconds = max(3.0, seconds * ctx.scale)
    agents = bench_vehicles("Ingest", VEHICLES)
    keys = [a.key for a in agents]
    url = ctx.server.url
    figures: dict = {"load": f"wrk -t{wrk.THREADS} -c{wrk.CONNECTIONS}", "seconds": seconds}
    with Server(workers=ctx.server.workers, module="bench.raw_server") as raw:
        figures["raw_asgi"] = _load(raw, keys, seconds, path="/bench/raw")
    figures["django_view"] = _load(ctx.server, keys, seconds, path="/bench/noop")
    wrk.run(url, keys, WARMUP_S, boot=wrk.boot_prefix())  # every vehicle online, keys looked up
    figures["single"] = _load(ctx.server, keys, seconds, count=True)
    figures["batch_50"] = _load(ctx.server, keys, seconds, batch=BATCH, count=True)
    figures["raw_inserts_1_per_commit"] = _raw_inserts(agents[0].vehicle_id, 1, seconds / 2)
    figures["raw_inserts_50_per_commit"] = _raw_inserts(agents[0].vehicle_id, BATCH, seconds / 2)
    figures["cpu_ms_per_single_report_in_process"] = _cpu_per_report(agents[1])
    figures["ratios"] = _ratios(figures)
    _show(ctx.config_name, figures)
    return figures


def _load(server, keys, seconds, *, path=wrk.REPORT_PATH, batch=1, count=False) -> dict:
    meter = ProcessMeter(server.processes())
    figures = wrk.run(server.url, keys, seconds, path=path, batch=batch)
    figures["server"] = meter.result()
    # CPU per request moves less with the neighbours' load than the rate does.
    rate = figures["requests_per_s"]
    cpu = figures["server"]["cpu_pct_of_one_core"]
    figures["server_cpu_ms_per_request"] = round(10 * cpu / rate, 3) if rate else None
    if count:
        figures["stored"] = _count_stored(figures)
    return figures


def _count_stored(figures: dict) -> dict:
    """Samples in the database of the run's boots, against what the 200s acknowledged.
    wrk stops with up to one report per connection in flight: those may be stored
    without the 200 having been counted (`stored_without_200`, at most 32 reports)."""
    stored = TelemetrySample.objects.filter(boot_id__startswith=figures["boot_prefix"])
    # The reports still in the server's queue when wrk stopped are written after it:
    # count once the number stops changing.
    rows, deadline = -1, time.monotonic() + 60
    while time.monotonic() < deadline:
        now = stored.aggregate(rows=Count("id"))["rows"]
        if now == rows:
            break
        rows = now
        time.sleep(0.5)
    distinct = (
        TelemetrySample.objects.filter(boot_id__startswith=figures["boot_prefix"])
        .values("vehicle_id", "boot_id", "seq")
        .distinct()
        .count()
    )
    accepted = figures["ok"] * figures["samples_per_report"]
    return {
        "acknowledged_samples": accepted,
        "rows_in_database": rows,
        "lost": max(0, accepted - distinct),
        "duplicated": rows - distinct,
        "stored_without_200": max(0, distinct - accepted),
    }


def _raw_inserts(vehicle_id: int, rows_per_commit: int, seconds: float) -> dict:
    """The same rows into the same table on one connection of the DB-API driver (no
    Django cursor), a transaction per `rows_per_commit` rows, as the server opens it
    (SQLite: BEGIN IMMEDIATE, WAL, synchronous=FULL)."""
    boot_id, seq, commits = secrets.token_hex(8), 0, 0
    marks = ", ".join(["?" if connection.vendor == "sqlite" else "%s"] * 10)
    sql = (
        "INSERT INTO vehicles_telemetrysample (vehicle_id, boot_id, seq, t, lat, lon, "
        f"heading, speed, battery, state, extras) VALUES ({marks}, NULL)"
    )
    adapt = connection.ops.adapt_datetimefield_value
    connection.ensure_connection()
    started = time.monotonic()
    until = started + seconds
    while time.monotonic() < until:
        now = datetime.now(UTC)
        rows = []
        for n in range(rows_per_commit):
            s = sample(seq + n, now - timedelta(seconds=0.1 * (rows_per_commit - 1 - n)))
            rows.append(
                (vehicle_id, boot_id, s["seq"], adapt(now), s["lat"], s["lon"], s["heading"],
                 s["speed"], s["battery"], s["state"])
            )  # fmt: skip
        with transaction.atomic():
            cursor = connection.connection.cursor()
            cursor.executemany(sql, rows)
            cursor.close()
        seq += rows_per_commit
        commits += 1
    wall = time.monotonic() - started
    return {
        "rows_per_commit": rows_per_commit,
        "commits_per_s": round(commits / wall, 1),
        "rows_per_s": round(seq / wall, 1),
        "connections": 1,
    }


def _ratios(f: dict) -> dict:
    """Each of our figures over each yardstick (requests to requests, rows to samples)."""
    ours = {
        "single_reports": f["single"]["requests_per_s"],
        "batch_samples": f["batch_50"]["samples_per_s"],
    }
    yardsticks = {
        "raw_asgi_requests": f["raw_asgi"]["requests_per_s"],
        "django_view_requests": f["django_view"]["requests_per_s"],
        "raw_inserts_1_per_commit": f["raw_inserts_1_per_commit"]["rows_per_s"],
        "raw_inserts_50_per_commit": f["raw_inserts_50_per_commit"]["rows_per_s"],
    }
    ratios = {}
    for name, value in ours.items():
        for against, yardstick in yardsticks.items():
            if name == "batch_samples" and against.endswith("_requests"):
                value_here = f["batch_50"]["requests_per_s"]  # a batch is one request
                key = f"batch_requests_vs_{against}"
            else:
                value_here, key = value, f"{name}_vs_{against}"
            ratios[key] = round(value_here / yardstick, 3) if yardstick else None
    return ratios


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
    def row(name, phase, per_s="requests_per_s", limit=""):
        cpu, per = phase["server"]["cpu_pct_of_one_core"], phase["server_cpu_ms_per_request"]
        return (name, f"{phase[per_s]:,.0f}", phase["p50_ms"], phase["p99_ms"], cpu, per,
                phase["wrk_cpu_pct_of_one_core"], limit)  # fmt: skip

    raw1, raw50 = f["raw_inserts_1_per_commit"], f["raw_inserts_50_per_commit"]
    rows = [
        ("ingest", "per s", "p50 ms", "p99 ms", "server CPU %", "CPU ms/request", "wrk CPU %",
         "limit"),
        row("yardstick: raw ASGI app, requests", f["raw_asgi"]),
        row("yardstick: bare Django view, requests", f["django_view"]),
        ("yardstick: raw inserts, 1 row/commit", f"{raw1['rows_per_s']:,.0f}", "", "", "", "", "",
         ""),
        ("yardstick: raw inserts, 50 rows/commit", f"{raw50['rows_per_s']:,.0f}", "", "", "", "",
         "", ""),
        row("one-sample reports", f["single"], limit=LIMITS["single_reports_per_s"]),
        row("batches of 50, samples", f["batch_50"], "samples_per_s",
            LIMITS["batch_samples_per_s"]),
    ]  # fmt: skip
    for name, ms in f["cpu_ms_per_single_report_in_process"].items():
        rows.append((f"CPU ms per report: {name.replace('_', ' ')}", ms, "", "", "", "", "", ""))
    for phase in ("single", "batch_50"):
        s = f[phase]["stored"]
        rows.append(
            (f"{phase}: lost / duplicated (in flight at the end)",
             f"{s['lost']} / {s['duplicated']} ({s['stored_without_200']})", "", "", "", "", "",
             "counted in the database")
        )  # fmt: skip
    print_table(f"Ingest ({config}), {f['load']}, {f['seconds']:g} s each", rows)
    ratio_rows = [("ratio", "ours / yardstick")]
    ratio_rows += [(name.replace("_", " "), value) for name, value in f["ratios"].items()]
    print_table(f"Ingest ({config}): each figure as a ratio of each yardstick", ratio_rows)
