"""A command for an offline vehicle: refused, or waiting a while when asked to."""

from datetime import timedelta

import pytest
import time_machine
from django.utils import timezone

from tasks import services
from tasks.models import State, Task
from tests.vehicles.test_report import post, sample
from vehicles import liveness
from vehicles.models import Vehicle

URL = "/api/v1/tasks/"


@pytest.fixture
def offline(world):
    """Alsvinn was last heard ten minutes ago."""
    Vehicle.objects.filter(pk=world.robot.pk).update(
        online=False, last_seen=timezone.now() - timedelta(minutes=10)
    )
    world.robot.refresh_from_db()
    return world


def follow(world, user=None, **extra):
    body = {
        "vehicle": world.robot.id,
        "kind": "follow_waypoints",
        "params": {"route_id": world.route.id},
        **extra,
    }
    return world.client(user or world.operator).post(URL, body, format="json")


def report(world, seq: int) -> dict:
    body = {"boot_id": "boot-0001", "samples": [sample(seq)]}
    return post(world, world.robot_key, body).json()


def test_a_command_to_an_offline_vehicle_is_refused_with_the_reason(offline):
    response = follow(offline)
    assert response.status_code == 400
    body = response.json()
    assert body["field"] == "when_offline"
    assert "Alsvinn is offline (no report for 10 min)" in body["error"]
    assert Task.objects.count() == 0


def test_a_vehicle_that_never_reported_is_offline_too(world):
    Vehicle.objects.filter(pk=world.robot.pk).update(online=False, last_seen=None)
    response = follow(world)
    assert response.status_code == 400 and "never reported" in response.json()["error"]


def test_when_offline_wait_keeps_it_waiting_for_offline_command_wait(offline, settings):
    settings.OFFLINE_COMMAND_WAIT = 60.0
    before = timezone.now()
    response = follow(offline, when_offline="wait")
    assert response.status_code == 201
    task = Task.objects.get(pk=response.json()["id"])
    assert task.state == State.QUEUED
    waited = (task.expires_at - before).total_seconds()
    assert 60.0 <= waited < 62.0


def test_a_vehicle_back_within_the_wait_gets_the_command(offline):
    task_id = follow(offline, when_offline="wait").json()["id"]
    directive = report(offline, 1)["directive"]
    assert directive["task_id"] == task_id


def test_a_vehicle_back_after_the_wait_is_given_nothing(offline, settings):
    settings.OFFLINE_COMMAND_WAIT = 60.0
    task_id = follow(offline, when_offline="wait").json()["id"]
    with time_machine.travel(timezone.now() + timedelta(seconds=61), tick=False):
        assert report(offline, 1)["directive"] is None
    assert Task.objects.get(pk=task_id).state == State.EXPIRED


def test_the_sweep_ends_a_wait_that_ran_out_while_the_vehicle_stayed_away(offline):
    task_id = follow(offline, when_offline="wait").json()["id"]
    later = timezone.now() + timedelta(seconds=61)
    liveness.sweep(now=later)
    task = Task.objects.get(pk=task_id)
    assert task.state == State.EXPIRED
    assert task.history.last().reason == "not started before it expired"


def test_an_online_vehicle_needs_no_when_offline(world):
    response = follow(world)
    assert response.status_code == 201
    task = Task.objects.get(pk=response.json()["id"])
    assert (task.expires_at - task.created_at).total_seconds() > 500  # DIRECTIVE_TTL


@pytest.mark.parametrize("value", ["later", "", True, 60, ["wait"]])
def test_any_other_when_offline_is_a_400_naming_the_field(offline, value):
    response = follow(offline, when_offline=value)
    assert response.status_code == 400 and response.json()["field"] == "when_offline"
    assert Task.objects.count() == 0


def test_a_viewer_gets_403_whether_or_not_it_says_wait(offline):
    assert follow(offline, offline.viewer, when_offline="wait").status_code == 403
    assert follow(offline, offline.viewer).status_code == 403


def test_stop_and_release_reach_an_offline_vehicle_without_waiting(offline):
    stop = offline.client(offline.operator).post(
        URL, {"vehicle": offline.robot.id, "kind": "stop"}, format="json"
    )
    assert stop.status_code == 200
    lifted = offline.client(offline.operator).post(
        URL, {"vehicle": offline.robot.id, "kind": "release"}, format="json"
    )
    assert lifted.status_code == 200


def test_the_charging_station_offline_refuses_plug_too(world):
    Vehicle.objects.filter(pk=world.charger.pk).update(online=False, last_seen=None)
    with pytest.raises(services.Refused) as refused:
        services.dispatch(vehicle=world.charger, kind="plug_cable")
    assert refused.value.field == "when_offline"
