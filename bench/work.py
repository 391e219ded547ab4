"""Work records: the worked-area update's cost per sample over a whole working day.

10 robots at 5 Hz for 10 hours (1.8 million samples), five on each of the demo farm's
fields, driving rows 3 m apart at 2 m/s with RTK noise, implement working in the rows
and lifted in the turns. The day is played in the periodic job's own rhythm: every 2 s
of samples are written straight into the table (untimed: the ingest benchmark measures
the report path), then one run of the job (tasks.work.tracker.update_all) is timed,
CPU and wall. The figure is the cost per sample in the day's first hour against its
last: the rasters, records and swath pieces grow all day, and the cost must not.

`make bench` plays the first hour (BENCH_WORK_HOURS, default 1; 10 is the whole day,
its middle eight hours fast-forwarded: see _periods), and `--scale` shortens it further.
"""

from __future__ import annotations

import math
import os
import random
import statistics
import time
from datetime import UTC, datetime, timedelta

from shapely.geometry import shape

from bench.common import print_table
from bench.provision import bench_vehicles
from fleet.geo import UtmFrame
from fleet.models import Field
from tasks.work import tracker
from tasks.work.models import WorkSwath
from vehicles.models import TelemetrySample, Vehicle

VEHICLES, RATE_HZ, HOURS = 10, 5, 10.0
JOB_S = 2.0  # the job's period (fleet.celery.WORK_INTERVAL_S)
FAST_FORWARD_S = 60.0  # between a long day's first and last hour (see _periods)
SPEED_MPS, WIDTH_M, NOISE_M = 2.0, 3.0, 0.02


class Driver:
    """One robot's rows over a field, row after row, over and over."""

    def __init__(self, field: Field, lane: int, seed: int) -> None:
        polygon = shape(field.boundary)
        self.frame = UtmFrame.around(polygon.centroid.y, polygon.centroid.x)
        xs, ys = zip(
            *(self.frame.to_xy(lat, lon) for lon, lat in polygon.exterior.coords), strict=True
        )
        self.x0, self.x1 = min(xs) + 2, max(xs) - 2
        self.y0, self.y1 = min(ys) + 2, max(ys) - 2
        self.rows = int((self.y1 - self.y0) // WIDTH_M)
        self.row = lane * (self.rows // 5)
        self.s = 0.0
        self.random = random.Random(seed)

    def step(self) -> tuple[float, float, float, bool]:
        """(lat, lon, heading, working) after one sample's drive."""
        length = self.x1 - self.x0
        turn = math.pi * WIDTH_M / 2
        self.s += SPEED_MPS / RATE_HZ
        if self.s >= length + turn:
            self.s -= length + turn
            self.row = (self.row + 1) % self.rows
        east = self.row % 2 == 0
        y = self.y0 + WIDTH_M / 2 + self.row * WIDTH_M
        if self.s < length:
            x = self.x0 + self.s if east else self.x1 - self.s
            heading, working = (90.0 if east else 270.0), True
        else:  # a half circle in the headland, implement up
            angle = (self.s - length) / (WIDTH_M / 2)
            x = (self.x1 if east else self.x0) + (1 if east else -1) * WIDTH_M / 2 * math.sin(angle)
            y += WIDTH_M / 2 * (1 - math.cos(angle))
            heading, working = (0.0, False)
        x += self.random.gauss(0, NOISE_M)
        y += self.random.gauss(0, NOISE_M)
        lat, lon = self.frame.to_latlon(x, y)
        return lat, lon, heading, working


def run(ctx) -> dict:
    # `make bench` plays the first hour (first 6 minutes against the last 6);
    # BENCH_WORK_HOURS=10 plays the whole day, its hours between the first and the last
    # fast-forwarded (see _periods).
    hours = float(os.environ.get("BENCH_WORK_HOURS", "1")) * ctx.scale
    agents = bench_vehicles("Work", VEHICLES, "robot_tractor")
    vehicles = list(Vehicle.objects.filter(id__in=[a.vehicle_id for a in agents]))
    Vehicle.objects.filter(id__in=[v.id for v in vehicles]).update(implement_width_m=WIDTH_M)
    fields = list(Field.objects.filter(farm__slug="apelsvoll").order_by("name"))
    drivers = [Driver(fields[n % len(fields)], n // len(fields), n) for n in range(VEHICLES)]
    # Three days back: a 10-hour day then ends before the track benchmark's (yesterday).
    start = datetime.now(UTC).replace(minute=0, second=0, microsecond=0) - timedelta(days=3)
    costs: dict[str, list[tuple[float, float, int]]] = {"first": [], "last": []}
    tracker._rasters.clear()
    drained = _drain(start)
    played_s, written, started = 0.0, 0, time.perf_counter()
    for period_s, window in _periods(hours):
        per_vehicle = int(period_s * RATE_HZ)
        _write(vehicles, drivers, start, written, per_vehicle)
        written += per_vehicle
        played_s += period_s
        now = start + timedelta(seconds=played_s + tracker.SETTLE_S)
        cpu, wall = time.process_time(), time.perf_counter()
        read = tracker.update_all(now=now)
        if window:
            costs[window].append((time.process_time() - cpu, time.perf_counter() - wall, read))
        if int(played_s) % 1800 < period_s:
            took = time.perf_counter() - started
            print(f"   {played_s / 3600:.1f} h played in {took:.0f} s", flush=True)
    if hours < 2:  # one stretch: its first tenth against its last
        every = costs["first"]
        tail = max(1, len(every) // 10)
        costs = {"first": every[:tail], "last": every[-tail:]}
    figures = {
        "vehicles": VEHICLES,
        "rate_hz": RATE_HZ,
        "hours": hours,
        "samples": written * VEHICLES,
        "swath_pieces": WorkSwath.objects.count(),
        "other_samples_read_first": drained,
        "first": _per_sample(costs["first"]),
        "last": _per_sample(costs["last"]),
        "window_minutes": round(len(costs["first"]) * JOB_S / 60, 1),
        "fast_forward_s": FAST_FORWARD_S if hours >= 2 else None,
    }
    _show(figures)
    return figures


def _drain(start: datetime) -> int:
    """Untimed: the job reads whatever other benchmarks left before the day starts. The
    day started 12 hours back and the job's first runs read the track benchmark's day
    (864,000 samples of a robot without a task, a few microseconds each) with its own:
    the first window's cost per sample came out 67 us against 1,808 for the last."""
    drained = 0
    while read := tracker.update_all(now=start):
        drained += read
    if drained:
        print(f"   {drained:,} samples of other benchmarks read first, untimed", flush=True)
    return drained


def _periods(hours: float):
    """(seconds of samples before each job run, the timed window or None), over the day.

    Up to two hours: every run in the job's own rhythm (JOB_S). A longer day: the first
    and the last hour in that rhythm, timed; the hours between them read by the same job
    once per FAST_FORWARD_S of samples, untimed. The day's samples, rasters, records and
    swath area are all there when the last hour starts, as after a real day (the job
    reads each sample once whatever its period); only the swath table holds fewer,
    larger pieces, and inserting into it costs the same. Played in full, the day took
    over six hours here."""
    hour_runs = int(3600 / JOB_S)
    if hours < 2:
        yield from ((JOB_S, "first") for _ in range(int(hours * 3600 / JOB_S)))
        return
    yield from ((JOB_S, "first") for _ in range(hour_runs))
    yield from ((FAST_FORWARD_S, None) for _ in range(int((hours - 2) * 3600 / FAST_FORWARD_S)))
    yield from ((JOB_S, "last") for _ in range(hour_runs))


def _write(vehicles, drivers, start, first: int, count: int) -> None:
    rows = []
    for vehicle, driver in zip(vehicles, drivers, strict=True):
        for n in range(first, first + count):
            lat, lon, heading, working = driver.step()
            rows.append(
                TelemetrySample(
                    vehicle=vehicle,
                    boot_id="bench-work",
                    seq=n,
                    t=start + timedelta(seconds=n / RATE_HZ),
                    lat=lat,
                    lon=lon,
                    heading=heading,
                    speed=SPEED_MPS,
                    battery=90.0 - n * 1e-5,
                    state="following_waypoints",
                    extras={"working": working},
                )
            )
    TelemetrySample.objects.bulk_create(rows)


def _per_sample(costs: list[tuple[float, float, int]]) -> dict:
    samples = sum(c[2] for c in costs) or 1
    runs_ms = [1000 * c[1] for c in costs]
    return {
        "cpu_us_per_sample": round(1e6 * sum(c[0] for c in costs) / samples, 1),
        "wall_us_per_sample": round(1e6 * sum(c[1] for c in costs) / samples, 1),
        "run_median_ms": round(statistics.median(runs_ms), 1),
        "run_max_ms": round(max(runs_ms), 1),
    }


def _show(figures: dict) -> None:
    first, last = figures["first"], figures["last"]
    window = f"{figures['window_minutes']:g} min"
    print_table(
        f"Worked-area update, {figures['vehicles']} vehicles x {figures['rate_hz']} Hz over "
        f"{figures['hours']:g} h ({figures['samples']:,} samples, one job run per {JOB_S:g} s"
        + (
            f"; the hours between the first and the last: one per {FAST_FORWARD_S:g} s)"
            if figures["fast_forward_s"]
            else ")"
        ),
        [
            ("", f"first {window}", f"last {window}", "last / first"),
            (
                "CPU per sample (us)",
                first["cpu_us_per_sample"],
                last["cpu_us_per_sample"],
                f"{last['cpu_us_per_sample'] / first['cpu_us_per_sample']:.2f}",
            ),
            (
                "wall per sample (us)",
                first["wall_us_per_sample"],
                last["wall_us_per_sample"],
                f"{last['wall_us_per_sample'] / first['wall_us_per_sample']:.2f}",
            ),
            (
                "job run, median / max (ms)",
                f"{first['run_median_ms']} / {first['run_max_ms']}",
                f"{last['run_median_ms']} / {last['run_max_ms']}",
                "",
            ),
        ],
    )
