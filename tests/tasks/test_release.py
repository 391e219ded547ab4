"""Release: lifting a Stop without a new task, one vehicle or the whole farm."""

from tasks.models import Task
from tests.vehicles.test_report import post, sample
from vehicles.models import Event, Vehicle

URL = "/api/v1/tasks/"


def release(world, user, vehicle):
    return world.client(user).post(URL, {"vehicle": vehicle.id, "kind": "release"}, format="json")


def stop_all(world, user=None):
    return world.client(user or world.operator).post(f"/api/v1/farms/{world.farm_a.slug}/stop-all")


def test_the_manned_tractor_is_released_after_stop_all_and_its_agent_hears_it(world):
    stop_all(world)
    answer = post(world, world.tractor_key, {"boot_id": "boot-0001", "samples": [sample(1)]})
    assert answer.json()["stop"] is True
    response = release(world, world.operator, world.tractor)
    assert response.status_code == 200 and response.json() == {"released": 1}
    world.tractor.refresh_from_db()
    assert not world.tractor.stop_requested and world.tractor.stop_note() is None
    assert Task.objects.count() == 0, "a release gives no task"
    answer = post(world, world.tractor_key, {"boot_id": "boot-0001", "samples": [sample(2)]})
    assert answer.json()["stop"] is False and answer.json()["directive"] is None
    assert Event.objects.filter(kind="release", vehicle=world.tractor).count() == 1


def test_every_vehicle_kind_can_be_released(world):
    stop_all(world)
    for vehicle in (world.robot, world.tractor, world.charger):
        assert release(world, world.owner, vehicle).status_code == 200
    assert not Vehicle.objects.filter(farm=world.farm_a, stop_requested=True).exists()


def test_a_stop_says_who_gave_it_when_and_how(world):
    stop_all(world)
    note = Vehicle.objects.get(pk=world.tractor.pk).live_state()["stopped"]
    assert note["by"] == "operator" and note["how"] == "Stop all" and note["at"].endswith("Z")


def test_releasing_a_vehicle_that_is_not_stopped_is_a_400_saying_so(world):
    response = release(world, world.operator, world.robot)
    assert response.status_code == 400
    assert response.json() == {
        "error": "Alsvinn is not stopped: there is no Stop to release",
        "field": "kind",
    }


def test_a_viewer_cannot_release_and_an_outsider_cannot_see_the_vehicle(world):
    stop_all(world)
    assert release(world, world.viewer, world.robot).status_code == 403
    assert release(world, world.outsider, world.robot).status_code == 404
    assert Vehicle.objects.get(pk=world.robot.pk).stop_requested


def test_release_all_lifts_every_stop_of_the_farm_and_no_other(world):
    url = f"/api/v1/farms/{world.farm_a.slug}/release-all"
    stop_all(world)
    world.client(world.outsider).post(
        URL, {"vehicle": world.robot_b.id, "kind": "stop"}, format="json"
    )
    assert world.client(world.viewer).post(url).status_code == 403
    assert world.client(world.outsider).post(url).status_code == 404
    response = world.client(world.operator).post(url)
    assert response.status_code == 200 and response.json() == {"released": 3}
    assert Vehicle.objects.get(pk=world.robot_b.pk).stop_requested, "farm B keeps its Stop"
    again = world.client(world.operator).post(url)
    assert again.status_code == 400 and "no vehicle" in again.json()["error"]


def test_the_api_shows_the_stop_and_the_schema_has_release_and_when_offline(world, tmp_path):
    from django.core.management import call_command

    stop_all(world)
    shown = world.client(world.viewer).get(f"/api/v1/vehicles/{world.robot.id}/").json()
    assert shown["stop"] is True and shown["stopped"]["how"] == "Stop all"
    call_command("spectacular", "--validate", "--fail-on-warn", "--file", str(tmp_path / "s.yml"))
    schema = (tmp_path / "s.yml").read_text()
    assert "/api/v1/farms/{slug}/release-all" in schema
    assert "when_offline" in schema and "- release" in schema
