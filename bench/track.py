"""Track query: one vehicle's day at 10 Hz (864,000 samples), simplified for the map and as GPX.

The day is a robot mowing strips: 200 m passes 3 m apart at 1.5 m/s with RTK
noise (about 2 cm), so simplification has real shape to keep. It is written
straight into the table (the ingest benchmark measures the report path).
Then, in this order: the periodic job builds the day's hourly pieces
(vehicles.track_hours; timed on its own), the map's simplified track is timed
through the farmer's API and in process with its parts (pieces read,
simplify), then once more with the pieces deleted (a query that builds them
itself, the cold case), and the full day's GPX through the farmer's streamed
export (`track.gpx`: first and last byte, size, the server's memory).
"""

from __future__ import annotations

import math
import random
import statistics
import threading
import time
from datetime import UTC, datetime, timedelta

import httpx
import numpy as np
from django.core.cache import cache
from django.db import connection, transaction
from django.db.models import Sum
from django.db.models.functions import Length
from django.utils import timezone

from bench.common import LIMITS, print_table
from bench.provision import bench_vehicles
from bench.stack import ProcessMeter
from vehicles import jobs, track_hours, tracks
from vehicles.models import TrackHour, Vehicle

RATE_HZ, SAMPLES, MAX_POINTS = 10, 864_000, 5000
PASS_M, STRIP_M, SPEED_MPS, NOISE_M = 200.0, 3.0, 1.5, 0.02
M_PER_DEG_LAT = 111_320.0


def run(ctx) -> dict:
    vehicle = Vehicle.objects.get(pk=bench_vehicles("Track", 1, "robot_tractor")[0].vehicle_id)
    day = datetime.now(UTC).replace(hour=0, minute=0, second=0, microsecond=0) - timedelta(days=1)
    written_s = _write_day(vehicle, day)
    start, end = day, day + timedelta(days=1)
    figures = {
        "samples": SAMPLES,
        "rate_hz": RATE_HZ,
        "max_points": MAX_POINTS,
        "write_seconds": round(written_s, 1),
        "pieces_job": _time_job(vehicle, day),
        "simplified_api": _time_api(ctx, vehicle, start, end),
        "simplified": _time_in_process(vehicle, start, end),
        "simplified_cold": _time_cold(vehicle, start, end),
        "gpx": _time_gpx(ctx, vehicle, start, end),
    }
    _show(ctx.config_name, figures)
    return figures


def _day_rows(vehicle_id: int, day: datetime):
    """The mower's samples: (vehicle, boot, seq, t, lat, lon, heading, speed, battery, state)."""
    rng = random.Random(8)
    lat0, lon0 = 60.8707, 10.6108
    m_per_deg_lon = M_PER_DEG_LAT * math.cos(math.radians(lat0))
    step = SPEED_MPS / RATE_HZ
    per_pass = int(PASS_M / step)
    adapt = connection.ops.adapt_datetimefield_value
    for seq in range(SAMPLES):
        strip, along = divmod(seq, per_pass)
        strip %= 60  # the field has 60 strips; the robot goes over it again and again
        north = along * step if strip % 2 == 0 else PASS_M - along * step
        east = strip * STRIP_M
        lat = lat0 + (north + rng.gauss(0, NOISE_M)) / M_PER_DEG_LAT
        lon = lon0 + (east + rng.gauss(0, NOISE_M)) / m_per_deg_lon
        heading = 0.0 if strip % 2 == 0 else 180.0
        moment = day + timedelta(seconds=seq / RATE_HZ)
        yield (
            vehicle_id,
            "trackday",
            seq,
            adapt(moment),
            lat,
            lon,
            heading,
            SPEED_MPS,
            80.0,
            "following_waypoints",
        )


def _write_day(vehicle: Vehicle, day: datetime) -> float:
    started = time.monotonic()
    columns = "vehicle_id, boot_id, seq, t, lat, lon, heading, speed, battery, state"
    with transaction.atomic(), connection.cursor() as cursor:
        if connection.vendor == "postgresql":
            raw = cursor.cursor  # psycopg's own cursor: COPY is the fast way in
            with raw.copy(f"COPY vehicles_telemetrysample ({columns}) FROM STDIN") as copy:
                for row in _day_rows(vehicle.id, day):
                    copy.write_row(row)
        else:
            cursor.executemany(
                f"INSERT INTO vehicles_telemetrysample ({columns}) VALUES "
                "(%s, %s, %s, %s, %s, %s, %s, %s, %s, %s)",
                _day_rows(vehicle.id, day),
            )
    if connection.vendor == "postgresql":
        with connection.cursor() as cursor:
            cursor.execute("ANALYZE vehicles_telemetrysample")
    # As ingest leaves it: the vehicle heard from, its newest sample the day's last.
    Vehicle.objects.filter(pk=vehicle.id).update(
        last_seen=timezone.now(), sample_time=day + timedelta(seconds=(SAMPLES - 1) / RATE_HZ)
    )
    return time.monotonic() - started


def _time_job(vehicle: Vehicle, day: datetime) -> dict:
    """The periodic job's run that builds the day's pieces (its first run: no mark yet, so
    it checks the last two days by count), as `run_jobs` or a Celery worker runs it."""
    cache.delete(track_hours.mark_key())
    began = time.monotonic()
    result = jobs.build_track_hours.apply()
    took = time.monotonic() - began
    result.get()
    pieces = TrackHour.objects.filter(
        vehicle=vehicle, hour__gte=day, hour__lt=day + timedelta(days=1)
    )
    sizes = pieces.aggregate(points=Sum(Length("points")))
    return {
        "ms": _ms(took),
        "pieces_written": result.result,
        "pieces_of_the_day": pieces.count(),
        "points": (sizes["points"] or 0) // track_hours.POINT.itemsize,
        "kilobytes": round((sizes["points"] or 0) / 1024, 1),
    }


def _time_api(ctx, vehicle: Vehicle, start: datetime, end: datetime, runs: int = 3) -> dict:
    """What the map waits for: the farmer's GET of the track, through the real server."""
    url = f"{ctx.server.url}/api/v1/vehicles/{vehicle.id}/track/"
    params = {"start": start.isoformat(), "end": end.isoformat(), "max_points": MAX_POINTS}
    times, points = [], 0
    with httpx.Client(headers=ctx.farmer.headers(), timeout=120) as client:
        for _ in range(runs):
            began = time.monotonic()
            answer = client.get(url, params=params)
            times.append(time.monotonic() - began)
            answer.raise_for_status()
            points = len(answer.json())
    return {
        "runs": runs,
        "median_ms": _ms(statistics.median(times)),
        "min_ms": _ms(min(times)),
        "points": points,
    }


def _time_in_process(vehicle: Vehicle, start: datetime, end: datetime, runs: int = 3) -> dict:
    """tracks.track() from the pieces, and its parts, so a miss names what costs the time."""
    totals, points = [], 0
    for _ in range(runs):
        began = time.monotonic()
        points = len(tracks.track(vehicle, start, end, MAX_POINTS))
        totals.append(time.monotonic() - began)
    # The two parts, as tracks.track() does them: the day's pieces in, simplification.
    began = time.monotonic()
    parts = track_hours.pieces_between(vehicle.id, start, end)
    joined = track_hours.Points.join(p for p, _ in parts)
    read = time.monotonic()
    keep = track_hours.simplified_indexes(np.column_stack((joined.lon, joined.lat)), MAX_POINTS)
    simplified = time.monotonic()
    return {
        "runs": runs,
        "median_ms": _ms(statistics.median(totals)),
        "points": points,
        "parts_ms": {
            "pieces_read": _ms(read - began),
            "simplify": _ms(simplified - read),
            "pieces": len(parts),
            "piece_points": len(joined),
            "kept": len(keep),
        },
    }


def _time_cold(vehicle: Vehicle, start: datetime, end: datetime) -> dict:
    """No pieces yet (the job has not run): the query builds the day's and answers."""
    TrackHour.objects.filter(vehicle=vehicle).delete()
    began = time.monotonic()
    points = len(tracks.track(vehicle, start, end, MAX_POINTS))
    took = time.monotonic() - began
    return {
        "ms": _ms(took),
        "points": points,
        "pieces_built": TrackHour.objects.filter(vehicle=vehicle).count(),
    }


def _time_gpx(ctx, vehicle: Vehicle, start: datetime, end: datetime) -> dict:
    """The full day through the farmer's streamed export, as a browser downloads it."""
    url = f"{ctx.server.url}/api/v1/vehicles/{vehicle.id}/track.gpx"
    params = {"start": start.isoformat(), "end": end.isoformat()}
    # A worker's first export imports what it needs (tens of MB): a minute of track
    # first, on a few connections so both workers have, keeps that out of the peak.
    warm = {"start": start.isoformat(), "end": (start + timedelta(minutes=1)).isoformat()}
    for _ in range(4):
        with httpx.Client(headers=ctx.farmer.headers(), timeout=60) as client:
            client.get(url, params=warm).raise_for_status()
    meter = ProcessMeter(ctx.server.processes())
    meter.sample()
    rss_before = meter.rss_max_mb
    done = threading.Event()

    def watch() -> None:
        while not done.wait(0.05):
            meter.sample()

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    size = points = 0
    first_byte, tail = None, b""
    began = time.monotonic()
    try:
        with (
            httpx.Client(headers=ctx.farmer.headers(), timeout=300) as client,
            client.stream("GET", url, params=params) as answer,
        ):
            answer.raise_for_status()
            for chunk in answer.iter_raw():
                if first_byte is None:
                    first_byte = time.monotonic() - began
                size += len(chunk)
                points += (tail + chunk).count(b"<trkpt ")  # one split at a chunk's end
                tail = chunk[-6:]
    finally:
        took = time.monotonic() - began
        done.set()
        watcher.join()
    return {
        "median_ms": _ms(took),
        "runs": 1,
        "first_byte_ms": _ms(first_byte or took),
        "points": points,
        "megabytes": round(size / 2**20, 1),
        "server_rss_mb": {"before": round(rss_before, 1), "peak": round(meter.rss_max_mb, 1)},
    }


def _ms(seconds: float) -> float:
    return round(seconds * 1000, 1)


def _show(config: str, f: dict) -> None:
    job, api, local, cold, gpx = (
        f["pieces_job"],
        f["simplified_api"],
        f["simplified"],
        f["simplified_cold"],
        f["gpx"],
    )
    rss = gpx["server_rss_mb"]
    rows = [
        ("track query (864,000 samples)", "ms", "points", "parts", "limit"),
        (
            "the job builds the day's pieces",
            job["ms"],
            job["points"],
            f"{job['pieces_of_the_day']} pieces, {job['kilobytes']} kB "
            f"({job['pieces_written']} written)",
            "",
        ),
        (
            "simplified, farmer API (median)",
            api["median_ms"],
            api["points"],
            "",
            LIMITS["track_simplified_ms"],
        ),
        (
            "simplified, in process (median)",
            local["median_ms"],
            local["points"],
            ", ".join(f"{k} {v}" for k, v in local["parts_ms"].items()),
            LIMITS["track_simplified_ms"],
        ),
        (
            "simplified, no pieces yet (builds them)",
            cold["ms"],
            cold["points"],
            f"{cold['pieces_built']} pieces built",
            "",
        ),
        (
            "full day as GPX, farmer API (streamed)",
            gpx["median_ms"],
            gpx["points"],
            f"{gpx['megabytes']} MB, first byte {gpx['first_byte_ms']} ms, server RSS "
            f"{rss['before']} -> {rss['peak']} MB",
            "",
        ),
    ]
    print_table(f"Track query ({config})", rows)
