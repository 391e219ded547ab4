"""The map's track from hourly pieces (vehicles.track_hours): the same shape as from the raw
samples, the range and max_points kept, late backlogs rebuilt, the job scheduled."""

import math
import random
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from django.core.cache import cache
from django.core.management import call_command
from django.utils import timezone
from shapely import LineString

from fleet.celery import beat_schedule
from vehicles import track_hours, tracks
from vehicles.models import TelemetrySample, TrackHour
from vehicles.track_hours import HOUR, SIMPLIFY_START_DEG, hour_of

LAT0, LON0 = 60.8707, 10.6108
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(LAT0))


@pytest.fixture(autouse=True)
def no_mark():
    """The job's mark lives in the cache, which outlives a test's database."""
    cache.clear()
    yield
    cache.clear()


def mow(
    start: datetime, seconds: int, *, boot="boot-0001", first_seq=0, east_m=0.0, skip=None
) -> list[TelemetrySample]:
    """A robot mowing 100 m strips 3 m apart at 1.5 m/s, 1 Hz, 2 cm noise."""
    rng = random.Random(first_seq)
    rows = []
    for n in range(seconds):
        t = start + timedelta(seconds=n)
        if skip and skip[0] <= t < skip[1]:
            continue
        strip, along = divmod(n * 1.5, 100.0)
        north = along if int(strip) % 2 == 0 else 100.0 - along
        east = east_m + (int(strip) % 20) * 3.0
        rows.append(
            TelemetrySample(
                vehicle_id=0,
                boot_id=boot,
                seq=first_seq + n,
                t=t,
                lat=LAT0 + (north + rng.gauss(0, 0.02)) / M_PER_DEG_LAT,
                lon=LON0 + (east + rng.gauss(0, 0.02)) / M_PER_DEG_LON,
            )
        )
    return rows


def store(vehicle, rows) -> list[TelemetrySample]:
    for row in rows:
        row.vehicle_id = vehicle.id
    return TelemetrySample.objects.bulk_create(rows)


@pytest.fixture
def day(world):
    """Two and a half hours of mowing in closed hours, a day ago; the robot reports now."""
    base = hour_of(timezone.now()) - timedelta(hours=30)
    start = base + timedelta(minutes=10)
    store(world.robot, mow(start, 9000))
    world.robot.last_seen = timezone.now()
    world.robot.save(update_fields=["last_seen"])
    return base, start, start + timedelta(seconds=8999)


def raw_coords(vehicle, start=None, end=None) -> np.ndarray:
    rows = TelemetrySample.objects.for_track(vehicle, start, end).values_list("lon", "lat")
    return np.array(rows, dtype=np.float64)


def reference_tolerance(coords: np.ndarray, max_points: int) -> float:
    """The tolerance the raw samples alone would be simplified at (the old algorithm)."""
    line, tolerance = LineString(coords), SIMPLIFY_START_DEG
    while len(line.simplify(tolerance, preserve_topology=False).coords) > max_points:
        tolerance *= 2
    return tolerance


def line_of(points: list[dict]) -> LineString:
    return LineString([(p["lon"], p["lat"]) for p in points])


@pytest.mark.parametrize("max_points", [60, 150, 5000])
def test_the_track_from_pieces_has_the_shape_of_the_raw_samples(world, day, max_points):
    answer = tracks.track(world.robot, None, None, max_points)

    coords = raw_coords(world.robot)
    assert 2 <= len(answer) <= max_points
    # Pieces were built for the three hours the range touches, and kept.
    assert TrackHour.objects.filter(vehicle=world.robot).count() == 3
    # Every raw sample is as close to the answer as simplification allows: the raw
    # samples' own tolerance, once more for the pieces' finest one and one doubling.
    tolerance = reference_tolerance(coords, max_points)
    assert (
        line_of(answer).hausdorff_distance(LineString(coords))
        <= 2 * tolerance + 2 * SIMPLIFY_START_DEG
    )
    times = [p["t"] for p in answer]
    assert times == sorted(times)
    everything = TelemetrySample.objects.for_track(world.robot)
    assert times[0] == tracks.iso_ms(everything.first().t)
    assert times[-1] == tracks.iso_ms(everything.last().t)
    # The same answer the second time, now read from the stored pieces only.
    assert tracks.track(world.robot, None, None, max_points) == answer


def test_a_range_that_starts_and_ends_mid_hour_keeps_to_it(world, day):
    base, _, _ = day
    start = base + timedelta(minutes=25, seconds=10, milliseconds=500)
    end = base + timedelta(hours=1, minutes=50)
    tracks.track(world.robot, None, None, 5000)  # the pieces, built whole

    answer = tracks.track(world.robot, start, end, 100)

    assert 2 <= len(answer) <= 100
    inside = TelemetrySample.objects.for_track(world.robot, start, end)
    assert answer[0]["t"] == tracks.iso_ms(inside.first().t)
    assert answer[-1]["t"] == tracks.iso_ms(inside.last().t)
    assert (answer[0]["lat"], answer[0]["lon"]) == (inside.first().lat, inside.first().lon)
    assert all(tracks.iso_ms(start) <= p["t"] <= tracks.iso_ms(end) for p in answer)
    coords = raw_coords(world.robot, start, end)
    tolerance = reference_tolerance(coords, 100)
    assert (
        line_of(answer).hausdorff_distance(LineString(coords))
        <= 2 * tolerance + 2 * SIMPLIFY_START_DEG
    )


def test_a_small_range_is_every_sample_as_before(world, day):
    _, start, _ = day
    answer = tracks.track(world.robot, start, start + timedelta(seconds=299), 5000)
    assert len(answer) == 300


def test_the_open_hour_comes_from_the_raw_samples(world):
    start = timezone.now() - timedelta(seconds=3600)
    store(world.robot, mow(start, 3600))

    answer = tracks.track(world.robot, None, None, 200)

    assert 2 <= len(answer) <= 200
    newest = TelemetrySample.objects.for_track(world.robot).last()
    assert answer[-1]["t"] == tracks.iso_ms(newest.t)
    # Only the closed hour has a piece (or none at all in the first minutes of the hour).
    assert {p.hour for p in TrackHour.objects.all()} <= {hour_of(start)}


def test_a_vehicle_that_stood_still_for_an_hour(world):
    start = hour_of(timezone.now()) - timedelta(hours=5)
    store(
        world.robot,
        [
            TelemetrySample(
                vehicle_id=0, boot_id="b", seq=n, lat=LAT0, lon=LON0, t=start + timedelta(seconds=n)
            )
            for n in range(3600)
        ],
    )
    answer = tracks.track(world.robot, None, None, 10)
    assert 1 <= len(answer) <= 10
    assert {(p["lat"], p["lon"]) for p in answer} == {(LAT0, LON0)}


def detour(base: datetime) -> tuple[list[TelemetrySample], tuple[float, float]]:
    """A backlog for the gap left in the mowing: out to a point 40 m east and back."""
    began = base + timedelta(hours=1, minutes=15)
    rows = []
    for n in range(600):
        east = 40.0 * (1 - abs(n - 300) / 300)
        rows.append(
            TelemetrySample(
                vehicle_id=0,
                boot_id="boot-0002",
                seq=n,
                t=began + timedelta(seconds=n),
                lat=LAT0,
                lon=LON0 + (100 + east) / M_PER_DEG_LON,
            )
        )
    return rows, (LAT0, LON0 + 140 / M_PER_DEG_LON)


@pytest.fixture
def gap_day(world):
    """As `day`, but the robot was out of reach from 1:15 to 1:25 of the second hour."""
    base = hour_of(timezone.now()) - timedelta(hours=30)
    gap = (base + timedelta(hours=1, minutes=15), base + timedelta(hours=1, minutes=25))
    store(world.robot, mow(base + timedelta(minutes=10), 9000, skip=gap))
    world.robot.last_seen = timezone.now()
    world.robot.save(update_fields=["last_seen"])
    return base


def reaches(answer: list[dict], point: tuple[float, float]) -> bool:
    return any(abs(p["lat"] - point[0]) < 1e-6 and abs(p["lon"] - point[1]) < 1e-6 for p in answer)


def test_the_job_builds_closed_hours_and_rebuilds_one_a_late_backlog_lands_in(world, gap_day):
    assert track_hours.build_due() > 0  # the first run: the last two days, by count
    piece = TrackHour.objects.get(vehicle=world.robot, hour=gap_day + HOUR)
    assert track_hours.build_due() == 0  # nothing new

    backlog, apex = detour(gap_day)
    store(world.robot, backlog)
    assert not reaches(tracks.track(world.robot, None, None, 5000), apex)  # stale until...
    assert track_hours.build_due() == 1  # ...the next run, which finds the new samples' hour

    rebuilt = TrackHour.objects.get(vehicle=world.robot, hour=gap_day + HOUR)
    assert rebuilt.samples == piece.samples + 600
    assert reaches(tracks.track(world.robot, None, None, 5000), apex)


def test_a_run_without_its_mark_finds_a_backlog_by_the_sample_count(world, gap_day):
    track_hours.build_due()
    backlog, apex = detour(gap_day)
    store(world.robot, backlog)
    cache.clear()  # the job's process restarted (the embedded cache is per process)

    assert track_hours.build_due() >= 1
    assert reaches(tracks.track(world.robot, None, None, 5000), apex)


def test_the_ingest_hook_drops_the_pieces_a_backlog_lands_in(
    world, gap_day, django_assert_num_queries
):
    track_hours.build_due()
    with django_assert_num_queries(0):  # samples of the open hour, the usual case
        track_hours.samples_stored(world.robot.id, [timezone.now() - timedelta(seconds=1)])
    backlog, apex = detour(gap_day)
    store(world.robot, backlog)

    track_hours.samples_stored(world.robot.id, [row.t for row in backlog])

    assert not TrackHour.objects.filter(vehicle=world.robot, hour=gap_day + HOUR).exists()
    assert reaches(tracks.track(world.robot, None, None, 5000), apex)  # rebuilt by the query
    assert TrackHour.objects.filter(vehicle=world.robot, hour=gap_day + HOUR).exists()


def test_the_job_is_scheduled_and_run_jobs_runs_it(world, day):
    schedule = beat_schedule(1.0)["track-hours"]
    assert schedule["task"] == "vehicles.jobs.build_track_hours"
    call_command("run_jobs", "--once")
    base, _, _ = day
    built = set(TrackHour.objects.filter(vehicle=world.robot).values_list("hour", flat=True))
    assert {base, base + HOUR, base + 2 * HOUR} <= built


def test_a_piece_keeps_its_points_and_times_exactly(world):
    hour = datetime(2026, 12, 1, 7, tzinfo=UTC)
    points = track_hours.Points(
        np.array([track_hours.epoch_ms(hour) + 1, track_hours.epoch_ms(hour) + 3_599_999]),
        np.array([60.123456789012345, 60.2]),
        np.array([10.5, 10.987654321098765]),
    )
    piece = TrackHour(hour=hour, samples=2, points=track_hours.encode(hour, points))
    again = track_hours.decode(piece)
    assert again.ms.tolist() == points.ms.tolist()
    assert again.lat.tolist() == points.lat.tolist() and again.lon.tolist() == points.lon.tolist()
    assert again.as_json()[1]["t"] == "2026-12-01T07:59:59.999Z"
