"""A season of telemetry: 20 million samples of 20 vehicles, and the figures again on it.

Run as `python -m bench --config season --only ingest,season`: the ingest
benchmark first on the empty table, then this. The season is written with COPY
(not through the API) into the month partitions (vehicles/partitions.py): each
vehicle works every fifth day from 1 June, 25,000 samples a day at 1 Hz from
07:00, a million samples each; then vacuumed and checkpointed, as autovacuum
keeps a table that fills over months. Then, on the full table: the ingest benchmark
again (against its rate on the empty table: the limit is within 10 %), the
track benchmark (a robot's day at 10 Hz, simplified and as GPX), and the
retention job: the oldest month dropped whole, against a DELETE of a month of
the same size (rolled back), and the nightly thinning of one day.
"""

from __future__ import annotations

import math
import time
from datetime import UTC, datetime, timedelta

from django.db import connection, transaction
from django.test.utils import override_settings

from bench import ingest, track
from bench.common import print_table
from bench.provision import bench_vehicles
from vehicles import partitions, retention

VEHICLES, PER_DAY, EVERY_DAYS, WORK_DAYS = 20, 25_000, 5, 40
START = datetime(2026, 6, 1, 7, 0, tzinfo=UTC)
COLUMNS = "vehicle_id, boot_id, seq, t, lat, lon, heading, speed, battery, state"
TYPES = ["int8", "text", "int8", "timestamptz"] + ["float8"] * 5 + ["text"]


def run(ctx) -> dict:
    vehicles = [a.vehicle_id for a in bench_vehicles("Season", VEHICLES, "robot_tractor")]
    figures: dict = {"vehicles": VEHICLES, "samples": VEHICLES * PER_DAY * WORK_DAYS}
    figures["copy"] = _copy(vehicles)
    print(f"   season written: {figures['copy']}", flush=True)
    figures["ingest"] = ingest.run(ctx)
    empty = ctx.extra.get("ingest")
    if empty:
        figures["ingest_vs_empty_table"] = {
            "single_reports": _ratio(figures["ingest"], empty, "single", "requests_per_s"),
            "batch_samples": _ratio(figures["ingest"], empty, "batch_50", "samples_per_s"),
        }
    figures["track"] = track.run(ctx)
    figures["retention"] = _retention()
    _show(figures)
    return figures


def _ratio(full: dict, empty: dict, phase: str, key: str) -> float:
    return round(full[phase][key] / empty[phase][key], 3)


def _rows(vehicle_id: int, index: int):
    for day in range(WORK_DAYS):
        start = START + timedelta(days=day * EVERY_DAYS + index % EVERY_DAYS)
        boot = f"season{index:02d}d{day:03d}"
        for seq in range(PER_DAY):
            angle = seq / 600.0
            yield (
                vehicle_id,
                boot,
                seq,
                start + timedelta(seconds=seq),
                60.87 + index * 1e-3 + 1e-3 * math.sin(angle),
                10.61 + 1e-3 * math.cos(angle),
                (seq * 0.6) % 360,
                1.5,
                80.0,
                "following_waypoints",
            )


def _copy(vehicles: list[int]) -> dict:
    month = partitions.month_start(START)
    last = partitions.month_start(START + timedelta(days=WORK_DAYS * EVERY_DAYS))
    have = set(partitions.months())
    while month <= last:
        if month not in have:
            partitions.add_month(month)
        month = partitions.next_month(month)
    started = time.monotonic()
    with transaction.atomic(), connection.cursor() as cursor:
        raw = cursor.cursor  # psycopg's own cursor: COPY is the fast way in
        sql = f"COPY vehicles_telemetrysample ({COLUMNS}) FROM STDIN (FORMAT BINARY)"
        with raw.copy(sql) as copy:
            copy.set_types(TYPES)
            for index, vehicle_id in enumerate(vehicles):
                for row in _rows(vehicle_id, index):
                    copy.write_row(row)
    copied = time.monotonic() - started
    # A season that came in over months was vacuumed and checkpointed as it came
    # (autovacuum); one that arrived in one COPY is not, and the first minutes on it
    # measured the autovacuum of 20 million fresh rows (BENCHMARKS.md). Settled first.
    settled = time.monotonic()
    with connection.cursor() as cursor:
        cursor.execute("VACUUM (ANALYZE) vehicles_telemetrysample")
        cursor.execute("CHECKPOINT")
    settled = time.monotonic() - settled
    with connection.cursor() as cursor:
        cursor.execute(
            "SELECT sum(pg_total_relation_size(inhrelid)) FROM pg_inherits"
            " WHERE inhparent = 'vehicles_telemetrysample'::regclass"
        )
        size = cursor.fetchone()[0]
    rows = len(vehicles) * PER_DAY * WORK_DAYS
    return {
        "seconds": round(copied, 1),
        "rows_per_s": round(rows / copied),
        "vacuum_and_checkpoint_s": round(settled, 1),
        "table_gb": round(float(size) / 2**30, 2),
    }


def _retention() -> dict:
    """The oldest month dropped whole; a month's DELETE for comparison (rolled back)."""
    now = datetime.now(UTC)
    first = partitions.month_start(START)
    second = partitions.next_month(first)
    figures = {}
    with connection.cursor() as cursor:
        cursor.execute(f"SELECT count(*) FROM {partitions.partition_name(second)}")
        figures["delete_month_rows"] = cursor.fetchone()[0]
        started = time.monotonic()
        with transaction.atomic():
            cursor.execute(
                "DELETE FROM vehicles_telemetrysample WHERE t >= %s AND t < %s",
                [datetime(second.year, second.month, 1, tzinfo=UTC),
                 datetime(partitions.next_month(second).year,
                          partitions.next_month(second).month, 1, tzinfo=UTC)],
            )  # fmt: skip
            figures["delete_month_s"] = round(time.monotonic() - started, 2)
            transaction.set_rollback(True)
        cursor.execute(f"SELECT count(*) FROM {partitions.partition_name(first)}")
        figures["dropped_month_rows"] = cursor.fetchone()[0]
    months_kept = (now.year - first.year) * 12 + now.month - first.month - 1
    with override_settings(TELEMETRY_KEEP_MONTHS=months_kept):
        started = time.monotonic()
        figures["samples_dropped"] = retention.drop_old_months(now)
        figures["drop_s"] = round(time.monotonic() - started, 3)
    started = time.monotonic()
    cutoff = retention.raw_cutoff(now)
    figures["nightly_thin_deleted"] = retention.thin(now=now, since=cutoff - timedelta(days=1))
    figures["nightly_thin_s"] = round(time.monotonic() - started, 2)
    return figures


def _show(f: dict) -> None:
    r, c = f["retention"], f["copy"]
    copied = f"{f['samples']:,} in {c['seconds']} s ({c['rows_per_s']:,}/s)"
    dropped = f"{r['dropped_month_rows']:,} samples in {r['drop_s']} s"
    deleted = f"{r['delete_month_rows']:,} samples in {r['delete_month_s']} s"
    thinned = f"{r['nightly_thin_deleted']:,} deleted in {r['nightly_thin_s']} s"
    rows = [
        ("season", "figure"),
        ("samples written with COPY", copied),
        ("table with its indexes", f"{c['table_gb']} GB"),
        ("ingest on the full table / on the empty one", str(f.get("ingest_vs_empty_table", "—"))),
        ("oldest month dropped whole", dropped),
        ("a month's DELETE (rolled back)", deleted),
        ("nightly thinning of one day", thinned),
    ]
    print_table("Season: 20 million samples of 20 vehicles (PostgreSQL, month partitions)", rows)
