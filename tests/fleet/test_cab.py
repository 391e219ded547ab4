"""The cab page and its state.json: followers of this tractor, their slot error, the advice."""

import pytest
from django.test import Client
from django.utils import timezone

from tasks import services
from tasks.models import State


def browser_as(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def follow(world, **extras):
    """The robot follows the tractor (right, λ = 7 m) and last reported `extras`."""
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_leader",
        params={"leader_id": world.tractor.id, "mode": "right"},
    )
    now = timezone.now()
    world.tractor.speed, world.tractor.last_seen = 1.67, now  # 6 km/h
    world.tractor.save()
    world.robot.extras, world.robot.last_seen, world.robot.max_speed_mps = extras, now, 1.8
    world.robot.save()
    return task


def state(world, user=None):
    return browser_as(user or world.owner).get(f"/cab/{world.tractor.id}/state.json")


def test_a_saturated_follower_gets_the_driver_told_to_slow_down(world):
    follow(world, slot_error_m=1.2, saturated=True, slot_speed_mps=1.9)
    answer = state(world)
    assert answer.status_code == 200
    body = answer.json()
    assert body["tractor"]["speed_kmh"] == 6.0
    assert (
        body["followers"][0] | {"name": "Alsvinn", "slot_error_m": 1.2, "saturated": True}
        == body["followers"][0]
    )
    # (0.9 · 1.8 − 0.12) / (1.9 / 1.67) = 1.318 m/s = 4.75 km/h, rounded down to 0.5 km/h
    assert body["advice"] == {
        "message": "slow down to 4.5 km/h",
        "words": "Slow down to",
        "target": "4.5 km/h",
        "target_speed_kmh": 4.5,
        "followers": ["Alsvinn"],
    }


def test_the_advice_is_in_the_drivers_language(world):
    follow(world, slot_error_m=1.2, saturated=True, slot_speed_mps=1.9)
    answer = browser_as(world.owner).get(
        f"/cab/{world.tractor.id}/state.json", headers={"accept-language": "nb"}
    )
    advice = answer.json()["advice"]
    assert (advice["words"], advice["target"]) == ("Sakk ned til", "4,5 km/h")


def test_a_follower_in_its_slot_gets_no_advice(world):
    follow(world, slot_error_m=0.03, saturated=False, slot_speed_mps=1.67)
    body = state(world).json()
    assert body["advice"] is None and body["followers"][0]["slot_error_m"] == 0.03


def test_an_agent_without_slot_speed_is_read_as_moving_with_the_tractor(world):
    follow(world, slot_error_m=2.0, saturated=True)
    assert state(world).json()["advice"]["message"] == "slow down to 5 km/h"  # 1.42 m/s


def test_an_offline_followers_old_report_gives_no_advice(world):
    follow(world, slot_error_m=3.0, saturated=True, slot_speed_mps=1.9)
    world.robot.last_seen = timezone.now() - timezone.timedelta(minutes=5)
    world.robot.save()
    body = state(world).json()
    assert body["advice"] is None and body["followers"][0]["online"] is False


def test_a_finished_follow_task_is_no_longer_on_the_cab(world):
    task = follow(world, slot_error_m=1.2, saturated=True, slot_speed_mps=1.9)
    task.advance(State.CANCELLED)
    body = state(world).json()
    assert body["followers"] == [] and body["advice"] is None


def test_the_cab_page_renders_for_a_viewer(world):
    page = browser_as(world.viewer).get(f"/cab/{world.tractor.id}/")
    assert page.status_code == 200
    assert f"/cab/{world.tractor.id}/state.json" in page.content.decode()


@pytest.mark.parametrize("path", ["/cab/{id}/", "/cab/{id}/state.json"])
def test_another_farms_tractor_is_a_404_and_strangers_log_in(world, path):
    url = path.format(id=world.tractor.id)
    assert browser_as(world.outsider).get(url).status_code == 404
    anonymous = Client().get(url)
    assert anonymous.status_code == 302 and "/login/" in anonymous["Location"]


def test_a_stop_in_force_is_on_the_cab_with_who_gave_it_and_when(world):
    services.stop_all(farm=world.farm_a, by=world.operator)
    stop = state(world).json()["tractor"]["stop"]
    assert stop["by"] == "operator" and stop["how"] == "Stop all" and stop["at"]
    services.release(vehicle=world.tractor, by=world.operator)
    assert state(world).json()["tractor"]["stop"] is None
