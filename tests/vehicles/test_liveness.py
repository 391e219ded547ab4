"""The liveness sweep: silent vehicles go offline once, and a fresh report always wins."""

from datetime import timedelta

import pytest
from asgiref.sync import async_to_sync
from django.core.management import call_command

from fleet.celery import beat_schedule
from fleet.live import farm_group
from tests.vehicles.conftest import START
from vehicles import liveness
from vehicles.jobs import sweep_liveness
from vehicles.models import Event, EventKind, Vehicle


@pytest.fixture(autouse=True)
def offline_after(settings):
    settings.OFFLINE_AFTER = 5.0


def seen(vehicle: Vehicle, seconds_ago: float) -> None:
    Vehicle.objects.filter(pk=vehicle.pk).update(
        online=True, last_seen=START - timedelta(seconds=seconds_ago)
    )


def test_a_vehicle_silent_for_offline_after_becomes_offline_with_one_event(world, clock):
    seen(world.robot, 6)
    assert liveness.sweep() == [world.robot.id]
    assert liveness.sweep() == []
    world.robot.refresh_from_db()
    assert world.robot.online is False
    assert list(Event.objects.filter(vehicle=world.robot).values_list("kind", flat=True)) == [
        EventKind.OFFLINE
    ]


def test_a_vehicle_heard_recently_stays_online(world, clock):
    seen(world.robot, 4)
    assert liveness.sweep() == []
    world.robot.refresh_from_db()
    assert world.robot.online
    assert not Event.objects.exists()


def test_a_report_that_lands_during_the_sweep_wins(world, clock):
    seen(world.robot, 6)
    # The sweep picked the vehicle, then a report arrived before it got to it.
    Vehicle.objects.filter(pk=world.robot.pk).update(last_seen=START)
    assert liveness.mark_offline(world.robot.id, START) is False
    world.robot.refresh_from_db()
    assert world.robot.online
    assert not Event.objects.exists()


def test_the_map_hears_the_vehicle_went_offline(
    world, clock, layer, django_capture_on_commit_callbacks
):
    channel = async_to_sync(layer.new_channel)()
    async_to_sync(layer.group_add)(farm_group(world.farm_a.id), channel)
    seen(world.robot, 6)
    with django_capture_on_commit_callbacks(execute=True):
        liveness.sweep()
    messages = [async_to_sync(layer.receive)(channel) for _ in range(2)]
    by_kind = {m["kind"]: m["payload"] for m in messages}
    assert by_kind["vehicle"]["id"] == world.robot.id
    assert by_kind["vehicle"]["online"] is False
    assert by_kind["event"]["kind"] == EventKind.OFFLINE


def test_the_sweep_job_and_run_jobs_do_the_same(world, clock):
    seen(world.robot, 6)
    seen(world.tractor, 60)
    assert sweep_liveness.delay().get() == 2
    seen(world.charger, 6)
    call_command("run_jobs", "--once")
    world.charger.refresh_from_db()
    assert world.charger.online is False


def test_the_beat_schedule_runs_the_sweep_at_the_configured_interval():
    schedule = beat_schedule(0.5)
    assert schedule["liveness-sweep"]["task"] == "vehicles.jobs.sweep_liveness"
    assert schedule["liveness-sweep"]["schedule"] == 0.5
    assert schedule["thin-telemetry"]["task"] == "vehicles.jobs.thin_telemetry"
