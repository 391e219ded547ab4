"""Rules: each condition gives one event, with hysteresis, live on the map and in the admin."""

from datetime import UTC, datetime, timedelta

import orjson
import pytest
from asgiref.sync import async_to_sync
from django.contrib.auth import get_user_model

from fleet.live import farm_group
from tasks import services
from tests.conftest import FARM_A_LAT, FARM_A_LON
from vehicles import liveness, rules
from vehicles.models import Event, EventKind

URL = "/api/agent/v1/report"
SETTLE_S = 30


@pytest.fixture(autouse=True)
def settings_for_rules(settings):
    settings.OFFLINE_AFTER = 5.0
    settings.EVENT_SETTLE = SETTLE_S
    settings.BATTERY_LOW = 25.0
    settings.BATTERY_LOW_BAND = 5.0


def stamp(seq: int) -> str:
    # The clock stands still between shifts; a millisecond per sample keeps each one newer.
    moment = datetime.now(UTC) + timedelta(milliseconds=seq)
    return moment.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


class Agent:
    """One vehicle's agent: numbered samples, each newer than the last."""

    def __init__(self, world, key: str) -> None:
        self.client, self.seq = world.agent(key), 0

    def report(self, task_status=(), **sample) -> dict:
        self.seq += 1
        body = {
            "boot_id": "boot-rules-1",
            "task_status": list(task_status),
            "samples": [
                {
                    "seq": self.seq,
                    "t": stamp(self.seq),
                    "lat": FARM_A_LAT,
                    "lon": FARM_A_LON,
                    "heading": 0.0,
                    "speed": 0.0,
                    "battery": 80.0,
                    "state": "idle",
                }
                | sample
            ],
        }
        response = self.client.post(URL, orjson.dumps(body), content_type="application/json")
        assert response.status_code == 200, response.content
        return response.json()


def kinds(vehicle) -> list[str]:
    return list(
        Event.objects.filter(vehicle=vehicle).order_by("time", "id").values_list("kind", flat=True)
    )


def test_a_vehicle_that_goes_silent_is_offline_once(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report()
    clock.shift(6)
    liveness.sweep()
    liveness.sweep()
    world.robot.refresh_from_db()
    assert not world.robot.online
    assert kinds(world.robot) == [EventKind.OFFLINE]


def test_back_online_is_announced_once_the_link_has_held(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report()
    clock.shift(6)
    liveness.sweep()
    robot.report()
    liveness.sweep()
    world.robot.refresh_from_db()
    assert world.robot.online  # the map knows at once ...
    assert kinds(world.robot) == [EventKind.OFFLINE]  # ... the farmer's inbox waits
    for _ in range(SETTLE_S // 2 + 1):
        clock.shift(2)
        robot.report()
        liveness.sweep()
    assert kinds(world.robot) == [EventKind.OFFLINE, EventKind.ONLINE]


def test_ten_link_flaps_in_a_minute_give_one_pair_of_events(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report()
    states = []
    for _ in range(10):  # silent 5.5 s, then one report: ten flaps in one minute
        clock.shift(5.5)
        liveness.sweep()
        world.robot.refresh_from_db()
        states.append(world.robot.online)
        clock.shift(0.5)
        robot.report()
    assert states == [False] * 10  # each flap was seen by the map
    for _ in range(SETTLE_S // 2 + 1):  # then the link holds
        clock.shift(2)
        robot.report()
        liveness.sweep()
    assert kinds(world.robot) == [EventKind.OFFLINE, EventKind.ONLINE]


def test_the_first_report_of_a_new_vehicle_is_no_event(world, clock):
    Agent(world, world.robot_key).report()
    assert kinds(world.robot) == []


def test_battery_low_is_one_event_while_the_battery_hovers_at_the_threshold(world, clock):
    tractor = Agent(world, world.tractor_key)
    for battery in (40, 24.9, 25.1, 24.8, 26, 24.9):
        clock.shift(1)
        tractor.report(battery=battery)
    assert kinds(world.tractor) == [EventKind.BATTERY_LOW]


def test_battery_low_fires_again_after_a_charge(world, clock):
    tractor = Agent(world, world.tractor_key)
    tractor.report(battery=24)
    tractor.report(battery=31)
    for _ in range(SETTLE_S // 2 + 1):
        clock.shift(2)
        tractor.report(battery=31)
        liveness.sweep()
    tractor.report(battery=24)
    assert kinds(world.tractor) == [EventKind.BATTERY_LOW, EventKind.BATTERY_LOW]
    assert "24 %" in Event.objects.filter(vehicle=world.tractor).first().message


def test_a_robot_leaving_the_farm_boundary_is_one_event(world, clock):
    robot = Agent(world, world.robot_key)
    outside = FARM_A_LAT + 0.0101  # the fence is 0.01 degrees from the yard
    for lat in (FARM_A_LAT, outside, FARM_A_LAT + 0.0099, outside):
        clock.shift(1)
        robot.report(lat=lat)
    assert kinds(world.robot) == [EventKind.LEFT_BOUNDARY]
    assert "farm boundary" in Event.objects.get(vehicle=world.robot).message


def test_a_robot_leaving_the_field_it_works_is_one_event(world, clock):
    world.route.field = world.field
    world.route.save()
    services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    robot = Agent(world, world.robot_key)
    field_lat = FARM_A_LAT + 0.003  # the field is a square around this point
    # It starts outside its field (driving in): that is not leaving it, and neither is
    # wobbling across the edge as it enters.
    for lat in (FARM_A_LAT, field_lat, FARM_A_LAT, field_lat):
        clock.shift(1)
        robot.report(lat=lat, state="following_waypoints")
    for _ in range(SETTLE_S // 2 + 1):  # working inside the field
        clock.shift(2)
        robot.report(lat=field_lat, state="following_waypoints")
        liveness.sweep()
    for lat in (field_lat + 0.0015, field_lat, field_lat + 0.0015):
        clock.shift(1)
        robot.report(lat=lat, state="following_waypoints")
    assert kinds(world.robot) == [EventKind.LEFT_BOUNDARY]
    assert "field" in Event.objects.get(vehicle=world.robot).message


def follow(robot: Agent, clock, seconds: int, waiting: bool) -> None:
    for _ in range(seconds):
        clock.shift(1)
        robot.report(state="following_leader", extras={"waiting_for_leader": waiting})
        liveness.sweep()


def test_a_follower_halted_by_a_lost_leader_link_is_one_event(world, clock):
    robot = Agent(world, world.robot_key)
    follow(robot, clock, 5, waiting=False)
    follow(robot, clock, 2, waiting=True)
    assert kinds(world.robot) == []  # not yet: it may be a hiccup
    follow(robot, clock, 2, waiting=True)
    assert kinds(world.robot) == [EventKind.LEADER_LOST]
    for _ in range(3):  # the link comes and goes
        follow(robot, clock, 1, waiting=False)
        follow(robot, clock, 4, waiting=True)
    assert kinds(world.robot) == [EventKind.LEADER_LOST]
    assert "leader" in Event.objects.get(vehicle=world.robot).message


def test_a_follower_waiting_a_moment_for_its_leader_is_no_event(world, clock):
    robot = Agent(world, world.robot_key)
    follow(robot, clock, 1, waiting=True)  # the first pose is on its way
    follow(robot, clock, 10, waiting=False)
    assert kinds(world.robot) == []


def test_a_follower_holding_for_its_leader_is_a_lost_leader(world, clock):
    robot = Agent(world, world.robot_key)
    for _ in range(4):
        clock.shift(1)
        robot.report(state="holding", extras={"reason": "leader_lost"})
        liveness.sweep()
    assert kinds(world.robot) == [EventKind.LEADER_LOST]


def test_holding_for_another_reason_is_not_a_lost_leader(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report(state="holding", extras={"reason": "link_lost"})
    assert kinds(world.robot) == []


def test_charging_started_and_finished(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report(state="going_to_charging_station")
    robot.report(state="charging", battery=20)
    robot.report(state="idle")
    robot.report(state="charging")  # a blip of the state machine is not a new charge
    clock.shift(1)
    robot.report(state="idle", battery=90)
    for _ in range(SETTLE_S // 2 + 1):
        clock.shift(2)
        robot.report(state="idle", battery=90)
        liveness.sweep()
    assert kinds(world.robot) == [
        EventKind.BATTERY_LOW,
        EventKind.CHARGING_STARTED,
        EventKind.CHARGING_FINISHED,
    ]
    assert "90 %" in Event.objects.filter(vehicle=world.robot).first().message


@pytest.mark.parametrize(
    "status, kind", [("succeeded", EventKind.TASK_SUCCEEDED), ("failed", EventKind.TASK_FAILED)]
)
def test_a_task_outcome_is_one_event(world, clock, status, kind):
    task = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    robot = Agent(world, world.robot_key)
    robot.report()
    outcome = {
        "task_id": task.id,
        "revision": task.revision,
        "status": status,
        "progress": 1.0,
        "message": "done" if status == "succeeded" else "stuck",
    }
    robot.report(task_status=[outcome])
    robot.report(task_status=[outcome])  # re-sent by store-and-forward
    assert kinds(world.robot) == [kind]


def test_a_failed_import_is_recorded_once(world, clock):
    first = rules.import_failed(
        farm_id=world.farm_a.id, file_name="rows.kml", problem="no coordinates", by=world.owner
    )
    again = rules.import_failed(
        farm_id=world.farm_a.id, file_name="rows.kml", problem="no coordinates", by=world.owner
    )
    assert first is not None and again is None
    event = Event.objects.get(kind=EventKind.IMPORT_FAILED)
    assert event.vehicle is None and "rows.kml: no coordinates" in event.message


def test_an_event_goes_live_to_the_farm_on_commit(
    world, clock, layer, django_capture_on_commit_callbacks
):
    channel = async_to_sync(layer.new_channel)()
    async_to_sync(layer.group_add)(farm_group(world.farm_a.id), channel)
    with django_capture_on_commit_callbacks(execute=True):
        Agent(world, world.tractor_key).report(battery=10)
    messages = []
    while len(messages) < 2:
        messages.append(async_to_sync(layer.receive)(channel))
    events = [m["payload"] for m in messages if m["kind"] == "event"]
    assert [e["kind"] for e in events] == [EventKind.BATTERY_LOW]
    assert events[0]["vehicle"] == world.tractor.id


def test_events_are_listed_in_the_admin(world, client, clock):
    Agent(world, world.tractor_key).report(battery=10)
    admin = get_user_model().objects.create_superuser("boss", "boss@example.org", "pw-123456")
    client.force_login(admin)
    page = client.get("/admin/vehicles/event/")
    assert page.status_code == 200
    assert "Arvaker battery at 10 %" in page.content.decode()


def test_the_sweep_settles_nothing_while_the_condition_holds(world, clock):
    robot = Agent(world, world.robot_key)
    robot.report(state="charging")
    clock.shift(timedelta(hours=1))
    robot.report(state="charging")
    liveness.sweep()
    assert kinds(world.robot) == [EventKind.CHARGING_STARTED]
