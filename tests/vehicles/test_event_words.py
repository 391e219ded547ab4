"""Events and vehicles' words in the reader's language: written once when a vehicle
reports (no reader's language known then), read in English or Norwegian by each."""

import pytest
from django.utils import translation

from tasks import services
from tasks.models import Route
from tests.vehicles.test_rules import Agent
from vehicles import said
from vehicles.models import Event, EventKind


@pytest.fixture(autouse=True)
def battery_rules(settings):
    settings.BATTERY_LOW = 25.0
    settings.BATTERY_LOW_BAND = 5.0
    settings.OFFLINE_AFTER = 7.5


def texts(world, language: str) -> list[str]:
    answer = world.client(world.viewer).get("/api/v1/events/", HTTP_ACCEPT_LANGUAGE=language)
    assert answer.status_code == 200
    return [event["text"] for event in answer.json()["results"]]


def test_a_reported_low_battery_reads_in_each_readers_language(world):
    Agent(world, world.robot_key).report(battery=19.6)
    event = Event.objects.get(kind=EventKind.BATTERY_LOW)
    name = world.robot.name
    # Stored in English for the admin and the e-mails, and as words for every reader.
    assert event.message == f"{name} battery at 20 %"
    assert (event.text_key, event.params["battery"]) == ("battery_low", 20)
    assert texts(world, "en") == [f"{name} battery at 20 %"]
    assert texts(world, "nb") == [f"{name} har 20 % batteri"]


def test_norwegian_numbers_have_a_decimal_comma(world):
    offline = said.Words("offline", {"vehicle": "Alsvinn", "seconds": 7.5})
    with translation.override("nb"):
        assert offline.shown() == "Alsvinn har ikke meldt seg på 7,5 s"
    assert offline.english() == "Alsvinn has not reported for 7.5 s"


def test_a_failed_task_says_why_in_norwegian_and_a_strangers_words_as_said(world):
    route = Route.objects.create(
        farm=world.farm_a, name="Row", points=[[60.87, 10.61], [60.871, 10.611]], length_m=120
    )
    robot = Agent(world, world.robot_key)
    robot.report()  # online
    task = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": route.id}
    )
    robot.report()  # delivered
    ours = {"task_id": task.id, "revision": 1, "status": "failed", "progress": 0.4}
    robot.report(task_status=[ours | {"message": "halted at 40 % (the task expired)"}])
    event = Event.objects.get(kind=EventKind.TASK_FAILED)
    assert event.message == "Follow waypoints: halted at 40 % (the task expired)"
    assert texts(world, "nb") == ["Kjør ruten: stanset ved 40 % (oppdraget gikk ut på tid)"]
    # A robot written by someone else may say anything: it is shown as it was said.
    with translation.override("nb"):
        assert said.phrase("hydraulics 3 at 212 bar") == "hydraulics 3 at 212 bar"
        assert said.phrase("joining (12.5 m to go)") == "på vei inn (12,5 m igjen)"


def test_an_event_written_before_its_words_were_kept_shows_its_text(world):
    Event.objects.create(farm=world.farm_a, kind="offline", message="Old robot went quiet")
    assert texts(world, "nb") == ["Old robot went quiet"]


def test_the_pages_get_the_templates_in_their_language(world, client):
    client.force_login(world.viewer)
    page = client.get(f"/farms/{world.farm_a.slug}/", HTTP_ACCEPT_LANGUAGE="nb")
    assert page.status_code == 200
    config = page.context["config"]["said"]
    assert config["events"]["battery_low"] == "%(vehicle)s har %(battery)s %% batteri"
    patterns = dict(config["phrases"])
    assert patterns[r"joining \(([0-9]+(?:\.[0-9]+)?) m to go\)"] == "på vei inn (%(a)s m igjen)"


def test_every_phrase_pattern_is_one_the_browser_can_run():
    # The browser compiles the same patterns: no Python-only syntax.
    for pattern, _template in said.PHRASES:
        assert "(?P" not in pattern and "(?<" not in pattern and "\\A" not in pattern, pattern


def test_a_whole_number_of_seconds_reads_without_decimals():
    offline = said.Words("offline", {"vehicle": "Alsvinn", "seconds": 5.0})
    assert offline.english() == "Alsvinn has not reported for 5 s"
