"""Telemetry retention: raw for TELEMETRY_RAW_DAYS, then one sample per second per vehicle."""

from datetime import UTC, datetime, timedelta

import pytest
from django.core.cache import cache

from tasks.models import State, Task
from vehicles import retention
from vehicles.jobs import THINNED_UNTIL, thin_telemetry
from vehicles.models import TelemetrySample

NOW = datetime(2026, 12, 13, 12, 0, 0, tzinfo=UTC)
OLD = NOW - timedelta(days=20)  # a whole second, past the raw period
RECENT = NOW - timedelta(days=1)


@pytest.fixture(autouse=True)
def raw_days(settings):
    settings.TELEMETRY_RAW_DAYS = 14.0
    cache.delete(THINNED_UNTIL)  # never cache.clear(): with Redis that empties a shared db


def track(vehicle, start: datetime, count: int, boot: str = "boot-ret-1", first_seq: int = 0):
    """`count` samples at 10 Hz from `start`."""
    TelemetrySample.objects.bulk_create(
        [
            TelemetrySample(
                vehicle=vehicle,
                boot_id=boot,
                seq=first_seq + k,
                t=start + timedelta(milliseconds=100 * k),
                lat=60.87,
                lon=10.61,
                battery=80.0,
                state="following_waypoints",
            )
            for k in range(count)
        ]
    )


def seqs(vehicle, start: datetime, end: datetime) -> list[int]:
    return list(
        TelemetrySample.objects.filter(vehicle=vehicle, t__gte=start, t__lt=end)
        .order_by("t")
        .values_list("seq", flat=True)
    )


def a_task(world, started: datetime, finished: datetime) -> Task:
    return Task.objects.create(
        vehicle=world.robot,
        kind="follow_waypoints",
        revision=1,
        state=State.SUCCEEDED,
        started_at=started,
        finished_at=finished,
        expires_at=finished,
    )


def test_old_samples_are_thinned_to_one_per_second_and_recent_ones_kept(world):
    track(world.robot, OLD, 50)
    track(world.robot, RECENT, 10, first_seq=100)
    assert TelemetrySample.objects.count() == 60
    deleted = retention.thin(now=NOW)
    assert deleted == 45
    assert seqs(world.robot, OLD, OLD + timedelta(seconds=5)) == [0, 10, 20, 30, 40]
    assert len(seqs(world.robot, RECENT, NOW)) == 10


def test_the_first_and_last_sample_of_a_task_are_never_deleted(world):
    track(world.robot, OLD, 50)
    a_task(world, OLD + timedelta(seconds=1.25), OLD + timedelta(seconds=3.55))
    retention.thin(now=NOW)
    assert seqs(world.robot, OLD, OLD + timedelta(seconds=5)) == [0, 10, 13, 20, 30, 35, 40]


def test_each_vehicle_keeps_its_own_second(world):
    track(world.robot, OLD, 20)
    track(world.tractor, OLD, 20)
    retention.thin(now=NOW)
    assert seqs(world.robot, OLD, NOW) == [0, 10]
    assert seqs(world.tractor, OLD, NOW) == [0, 10]


def test_thinning_twice_deletes_nothing_more(world):
    track(world.robot, OLD, 30)
    assert retention.thin(now=NOW) == 27
    assert retention.thin(now=NOW) == 0
    assert TelemetrySample.objects.count() == 3


def test_the_job_thins_and_goes_on_from_where_it_stopped(world):
    track(world.robot, OLD, 30)
    assert thin_telemetry.delay().get() == 27
    assert cache.get(THINNED_UNTIL) is not None
    # Samples far behind the mark (a week before it) are left for a full pass.
    track(world.robot, OLD - timedelta(days=10), 30, first_seq=1000)
    assert thin_telemetry.delay().get() == 0
    assert retention.thin(now=datetime.now(UTC)) == 27


def test_months_past_the_kept_ones_are_dropped_and_none_by_default(world, settings):
    track(world.robot, datetime(2026, 8, 31, 23, 59, 59, tzinfo=UTC), 5)
    track(world.robot, datetime(2026, 10, 2, tzinfo=UTC), 5, first_seq=100)
    assert retention.drop_old_months(NOW) == 0  # TELEMETRY_KEEP_MONTHS 0: every season kept
    assert TelemetrySample.objects.count() == 10

    settings.TELEMETRY_KEEP_MONTHS = 2  # October and November, and December under way
    assert retention.drop_old_months(NOW) == 5

    assert sorted(TelemetrySample.objects.values_list("seq", flat=True)) == list(range(100, 105))
