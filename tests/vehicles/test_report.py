"""POST /api/agent/v1/report: keys, idempotent samples, atomic batches, directives, stop."""

import math
from datetime import UTC, datetime, timedelta, timezone

import orjson
import pytest

from tasks import services
from tasks.models import State, Task
from tests.conftest import report_sample as sample
from tests.conftest import square
from vehicles.models import TelemetrySample

URL = "/api/agent/v1/report"


def post(world, key: str, body) -> object:
    raw = body if isinstance(body, bytes) else orjson.dumps(body)
    return world.agent(key).post(URL, raw, content_type="application/json")


@pytest.fixture
def world(world):
    return world


def test_it_rejects_a_missing_or_unknown_key(world):
    body = {"boot_id": "boot-0001", "samples": [sample(1)]}
    assert world.client().post(URL, body, format="json").status_code == 401
    assert post(world, "fk_not-a-key", body).status_code == 401
    assert TelemetrySample.objects.count() == 0


def test_it_rejects_a_revoked_key(world):
    world.robot.keys.first().revoke()
    response = post(world, world.robot_key, {"boot_id": "boot-0001", "samples": [sample(1)]})
    assert response.status_code == 401


def test_it_stores_samples_and_acks_the_highest_seq(world):
    response = post(
        world,
        world.robot_key,
        {"boot_id": "boot-0001", "samples": [sample(1), sample(2), sample(3)]},
    )
    assert response.status_code == 200
    assert response.json()["acked_seq"] == 3
    assert TelemetrySample.objects.filter(vehicle=world.robot).count() == 3
    world.robot.refresh_from_db()
    assert world.robot.online and world.robot.battery == 80.0


def test_a_key_writes_only_its_own_vehicle(world):
    post(world, world.robot_b_key, {"boot_id": "boot-0001", "samples": [sample(1)]})
    assert TelemetrySample.objects.filter(vehicle=world.robot).count() == 0
    assert TelemetrySample.objects.filter(vehicle=world.robot_b).count() == 1


def test_a_resent_batch_stores_nothing_twice(world):
    body = {"boot_id": "boot-0001", "samples": [sample(1), sample(2)]}
    post(world, world.robot_key, body)
    again = post(world, world.robot_key, body | {"samples": body["samples"] + [sample(3)]})
    assert again.json()["acked_seq"] == 3
    assert TelemetrySample.objects.filter(vehicle=world.robot).count() == 3


def test_a_sample_keeps_its_time_whatever_zone_it_was_written_in(world):
    at = datetime.now(UTC).replace(microsecond=123456) - timedelta(minutes=5)
    oslo = at.astimezone(timezone(timedelta(hours=1))).isoformat()
    utc = (at + timedelta(seconds=1)).isoformat().replace("+00:00", "Z")
    body = {"boot_id": "boot-0001", "samples": [sample(1, t=oslo), sample(2, t=utc)]}
    assert post(world, world.robot_key, body).status_code == 200
    stored = TelemetrySample.objects.filter(vehicle=world.robot).order_by("seq")
    assert [s.t for s in stored] == [at, at + timedelta(seconds=1)]


def test_a_stored_time_is_found_by_the_times_the_orm_asks_with(world):
    # The report path writes times itself (fleet.rows.time_adapter); with SQLite they
    # are text, so they must be the ORM's text to the character, whole seconds too.
    whole = datetime.now(UTC).replace(microsecond=0) - timedelta(minutes=5)
    times = [whole, whole + timedelta(microseconds=250_000)]
    written = [t.isoformat().replace("+00:00", "Z") for t in times]
    body = {"boot_id": "boot-0001", "samples": [sample(n, t=t) for n, t in enumerate(written)]}
    assert post(world, world.robot_key, body).status_code == 200
    samples = TelemetrySample.objects.filter(vehicle=world.robot)
    assert [samples.get(t=t).seq for t in times] == [0, 1]
    assert list(samples.filter(t__gt=whole).values_list("seq", flat=True)) == [1]


def test_extras_are_stored_as_sent_in_a_lone_sample_and_in_a_batch(world):
    # PostgreSQL writes a lone sample and a batch with different statements (writes.py).
    alone = {"boot_id": "boot-0001", "samples": [sample(1, extras={"slot_error_m": 0.04})]}
    batch = [sample(2, extras={"mode": "follow", "trace": [1, 2]}), sample(3)]
    assert post(world, world.robot_key, alone).status_code == 200
    assert (
        post(world, world.robot_key, {"boot_id": "boot-0001", "samples": batch}).status_code == 200
    )
    stored = TelemetrySample.objects.filter(vehicle=world.robot).order_by("seq")
    assert [s.extras for s in stored] == [
        {"slot_error_m": 0.04},
        {"mode": "follow", "trace": [1, 2]},
        None,
    ]


def test_a_redrawn_farm_fence_reaches_the_robot_with_its_next_answer(world):
    first = post(world, world.robot_key, {"boot_id": "boot-0001", "samples": [sample(1)]})
    fence = first.json()["config"]["farm_boundary"]
    assert fence == ring_of(world.farm_a)
    world.farm_a.boundary = square(world.farm_a.lat, world.farm_a.lon, 0.02)
    world.farm_a.save()
    second = post(world, world.robot_key, {"boot_id": "boot-0001", "samples": [sample(2)]})
    assert second.json()["config"]["farm_boundary"] == ring_of(world.farm_a) != fence
    # Another farm's robot hears its own farm's fence (it has none), not farm A's.
    other = post(world, world.robot_b_key, {"boot_id": "boot-0001", "samples": [sample(1)]})
    assert other.json()["config"]["farm_boundary"] is None


def ring_of(farm) -> list[list[float]]:
    return [[lat, lon] for lon, lat in farm.boundary["coordinates"][0]]


def test_acked_seq_follows_the_boot_of_each_report(world):
    post(world, world.robot_key, {"boot_id": "boot-new1", "samples": [sample(9)]})
    old = post(world, world.robot_key, {"boot_id": "boot-old1", "samples": [sample(4)]})
    assert old.json()["acked_seq"] == 4
    again = post(world, world.robot_key, {"boot_id": "boot-new1", "samples": []})
    assert again.json()["acked_seq"] == 9


@pytest.mark.parametrize(
    "bad, field",
    [
        ({"lat": 91.0}, "lat"),
        ({"speed": math.nan}, "speed"),
        ({"battery": 120.0}, "battery"),
        ({"seq": None}, "seq"),
        ({"t": "1970-01-01T00:00:00.000Z"}, "t"),
        ({"t": "yesterday"}, "t"),
        ({"heading": -5}, "heading"),
    ],
)
def test_a_batch_with_one_bad_sample_stores_nothing_and_names_it(world, bad, field):
    samples = [sample(1), sample(2) | bad, sample(3)]
    body = {"boot_id": "boot-0001", "samples": samples}
    # Python's json writes NaN; the server must still say which sample carried it.
    raw = (
        orjson.dumps(body)
        if not any(isinstance(v, float) and math.isnan(v) for v in bad.values())
        else None
    )
    if raw is None:
        import json

        raw = json.dumps(body).encode()
    response = post(world, world.robot_key, raw)
    assert response.status_code == 400
    problems = response.json()["problems"]
    assert {"sample": 1, "field": field} in [
        {k: p[k] for k in ("sample", "field")} for p in problems
    ]
    assert TelemetrySample.objects.count() == 0


def test_a_body_that_is_not_json_is_a_400(world):
    response = post(world, world.robot_key, b"{not json")
    assert response.status_code == 400
    assert response.json()["problems"][0]["field"] == "body"


def test_the_answer_carries_the_current_directive_once_per_revision(world):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"route_id": world.route.id},
        by=world.operator,
    )
    answer = post(world, world.robot_key, {"boot_id": "boot-0001", "samples": []}).json()
    assert answer["directive"]["task_id"] == task.id
    assert answer["directive"]["revision"] == task.revision
    assert answer["directive"]["params"]["waypoints"] == world.route.points
    task.refresh_from_db()
    assert task.state == State.SENT


def test_task_status_moves_the_task_and_only_for_its_revision(world):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"route_id": world.route.id},
        by=world.operator,
    )
    post(
        world,
        world.robot_key,
        {
            "boot_id": "boot-0001",
            "task_status": [
                {"task_id": task.id, "revision": task.revision - 1, "status": "failed"}
            ],
        },
    )
    task.refresh_from_db()
    assert task.state != State.FAILED
    post(
        world,
        world.robot_key,
        {
            "boot_id": "boot-0001",
            "task_status": [
                {
                    "task_id": task.id,
                    "revision": task.revision,
                    "status": "running",
                    "progress": 0.5,
                }
            ],
        },
    )
    task.refresh_from_db()
    assert (task.state, task.progress) == (State.RUNNING, 0.5)
    post(
        world,
        world.robot_key,
        {
            "boot_id": "boot-0001",
            "task_status": [
                {
                    "task_id": task.id,
                    "revision": task.revision,
                    "status": "succeeded",
                    "progress": 1,
                }
            ],
        },
    )
    task.refresh_from_db()
    assert task.state == State.SUCCEEDED
    answer = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()
    assert answer["directive"] is None


def test_stop_preempts_a_running_task_and_the_next_report_carries_it(world):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"route_id": world.route.id},
        by=world.operator,
    )
    post(
        world,
        world.robot_key,
        {
            "boot_id": "boot-0001",
            "task_status": [{"task_id": task.id, "revision": task.revision, "status": "running"}],
        },
    )
    services.stop(vehicle=world.robot, by=world.operator)
    answer = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()
    assert answer["stop"] is True and answer["directive"] is None
    task.refresh_from_db()
    assert task.state == State.CANCELLED


def test_an_expired_directive_is_never_sent(world):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"route_id": world.route.id},
        by=world.operator,
    )
    Task.objects.filter(pk=task.pk).update(expires_at=datetime.now(UTC) - timedelta(seconds=1))
    answer = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()
    assert answer["directive"] is None
    task.refresh_from_db()
    assert task.state == State.EXPIRED


def test_a_key_cannot_move_another_vehicles_task(world):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"route_id": world.route.id},
        by=world.operator,
    )
    post(
        world,
        world.robot_b_key,
        {
            "boot_id": "boot-0001",
            "task_status": [{"task_id": task.id, "revision": task.revision, "status": "succeeded"}],
        },
    )
    task.refresh_from_db()
    assert task.state == State.QUEUED
    answer = post(world, world.robot_b_key, {"boot_id": "boot-0001"}).json()
    assert answer["directive"] is None


def test_the_answer_gives_the_config_with_the_farm_fence(world):
    config = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()["config"]
    assert config["max_speed_mps"] == world.robot.max_speed_mps
    assert len(config["farm_boundary"]) == 5
    assert config["offline_after_s"] > 0


def test_an_older_backlog_does_not_move_the_vehicle_back(world):
    post(world, world.robot_key, {"boot_id": "boot-0001", "samples": [sample(5, lat=60.9)]})
    old_time = (datetime.now(UTC) - timedelta(minutes=5)).isoformat()
    post(
        world,
        world.robot_key,
        {"boot_id": "boot-0001", "samples": [sample(1, lat=60.8, t=old_time)]},
    )
    world.robot.refresh_from_db()
    assert world.robot.lat == 60.9
    assert TelemetrySample.objects.filter(vehicle=world.robot).count() == 2


def test_a_robot_is_told_where_its_charging_station_is(world):
    from vehicles.agent import store as ingest

    ingest.forget_charging_stations()  # kept a few seconds per process, by farm id
    world.charger.m2m_host, world.charger.m2m_port = "127.0.0.1", 47010
    world.charger.save()
    config = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()["config"]
    assert config["charging_station"] == {
        "name": "ACS",
        "lat": world.charger.lat,
        "lon": world.charger.lon,
        "m2m": {"host": "127.0.0.1", "port": 47010},
    }
    tractor = post(world, world.tractor_key, {"boot_id": "boot-0001"}).json()["config"]
    assert tractor["charging_station"] is None


def test_a_robot_hears_the_station_endpoint_as_soon_as_the_station_reports_it(world):
    from vehicles.agent import store as ingest

    ingest.forget_charging_stations()
    before = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()["config"]
    assert before["charging_station"]["m2m"] is None  # the station has not reported yet
    post(
        world,
        world.charger_key,
        {"boot_id": "boot-acs1", "m2m": {"host": "127.0.0.1", "port": 47011}},
    )
    after = post(world, world.robot_key, {"boot_id": "boot-0001"}).json()["config"]
    assert after["charging_station"]["m2m"] == {"host": "127.0.0.1", "port": 47011}
