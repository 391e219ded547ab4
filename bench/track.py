"""Track query: one vehicle's day at 10 Hz (864,000 samples), simplified for the map and as GPX.

The day is a robot mowing strips: 200 m passes 3 m apart at 1.5 m/s with RTK
noise (about 2 cm), so simplification has real shape to keep. It is written
straight into the table (the ingest benchmark measures the report path);
then the map's simplified track is timed through the farmer's API and in
process with its parts (query, simplify, answer), and the full day's GPX
export with tasks.formats.write_route.
"""

from __future__ import annotations

import math
import random
import statistics
import time
from datetime import UTC, datetime, timedelta

import httpx
import numpy as np
from django.db import connection, transaction

from bench.common import LIMITS, print_table
from bench.provision import bench_vehicles
from vehicles import tracks
from vehicles.models import TelemetrySample, Vehicle

RATE_HZ, SAMPLES, MAX_POINTS = 10, 864_000, 5000
PASS_M, STRIP_M, SPEED_MPS, NOISE_M = 200.0, 3.0, 1.5, 0.02
M_PER_DEG_LAT = 111_320.0


def run(ctx) -> dict:
    vehicle = Vehicle.objects.get(pk=bench_vehicles("Track", 1, "robot_tractor")[0].vehicle_id)
    day = datetime.now(UTC).replace(hour=0, minute=0, second=0, microsecond=0) - timedelta(days=1)
    written_s = _write_day(vehicle, day)
    start, end = day, day + timedelta(days=1)
    figures = {"samples": SAMPLES, "rate_hz": RATE_HZ, "max_points": MAX_POINTS,
               "write_seconds": round(written_s, 1),
               "simplified_api": _time_api(ctx, vehicle, start, end),
               "simplified": _time_in_process(vehicle, start, end),
               "gpx": _time_gpx(vehicle, start, end)}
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
        yield (vehicle_id, "trackday", seq, adapt(moment), lat, lon, heading, SPEED_MPS,
               80.0, "following_waypoints")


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
            cursor.executemany(f"INSERT INTO vehicles_telemetrysample ({columns}) VALUES "
                               "(%s, %s, %s, %s, %s, %s, %s, %s, %s, %s)",
                               _day_rows(vehicle.id, day))
    if connection.vendor == "postgresql":
        with connection.cursor() as cursor:
            cursor.execute("ANALYZE vehicles_telemetrysample")
    return time.monotonic() - started


def _time_api(ctx, vehicle: Vehicle, start: datetime, end: datetime, runs: int = 2) -> dict:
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
    return {"runs": runs, "median_ms": _ms(statistics.median(times)),
            "min_ms": _ms(min(times)), "points": points}


def _time_in_process(vehicle: Vehicle, start: datetime, end: datetime, runs: int = 1) -> dict:
    """tracks.track() and its parts, so a miss names what costs the time."""
    totals, points = [], 0
    for _ in range(runs):
        began = time.monotonic()
        points = len(tracks.track(vehicle, start, end, MAX_POINTS))
        totals.append(time.monotonic() - began)
    # The two big parts, as tracks.track() does them: positions in, simplification.
    began = time.monotonic()
    rows = np.array(TelemetrySample.objects.for_track(vehicle, start, end)
                    .values_list("id", "lon", "lat"), dtype=np.float64).reshape(-1, 3)
    queried = time.monotonic()
    keep = tracks._simplified_indexes(rows[:, 1:], MAX_POINTS)
    simplified = time.monotonic()
    return {"runs": runs, "median_ms": _ms(statistics.median(totals)), "points": points,
            "parts_ms": {"positions_query": _ms(queried - began),
                         "simplify": _ms(simplified - queried), "kept": len(keep)}}


def _time_gpx(vehicle: Vehicle, start: datetime, end: datetime) -> dict:
    from tasks.formats import write_route

    began = time.monotonic()
    rows = list(TelemetrySample.objects.for_track(vehicle, start, end)
                .values_list("t", "lat", "lon", "speed"))
    queried = time.monotonic()
    body = write_route([(lat, lon) for _, lat, lon, _ in rows], [s for *_, s in rows], "gpx",
                       vehicle.name, times=[t for t, *_ in rows])
    done = time.monotonic()
    return {"median_ms": _ms(done - began), "runs": 1, "points": len(rows),
            "megabytes": round(len(body) / 2**20, 1),
            "parts_ms": {"query_and_rows": _ms(queried - began),
                         "write_route": _ms(done - queried)}}


def _ms(seconds: float) -> float:
    return round(seconds * 1000, 1)


def _show(config: str, f: dict) -> None:
    api, local, gpx = f["simplified_api"], f["simplified"], f["gpx"]
    rows = [("track query (864,000 samples)", "ms", "points", "parts", "limit"),
            ("simplified, farmer API (median)", api["median_ms"], api["points"], "",
             LIMITS["track_simplified_ms"]),
            ("simplified, in process (median)", local["median_ms"], local["points"],
             ", ".join(f"{k} {v}" for k, v in local["parts_ms"].items()),
             LIMITS["track_simplified_ms"]),
            ("full day as GPX", gpx["median_ms"], gpx["points"],
             ", ".join(f"{k} {v}" for k, v in gpx["parts_ms"].items()), "")]
    print_table(f"Track query ({config})", rows)
