"""The doorbell: a vehicle waiting on POST /api/agent/v1/wait hears of a command at once."""

import asyncio
import time

import orjson
import pytest
from asgiref.sync import sync_to_async
from asgiref.testing import ApplicationCommunicator
from channels.testing import HttpCommunicator

from fleet import live
from fleet.asgi import application
from tests.conftest import now_iso
from tests.waiting import wait_until_async
from vehicles.agent import doorbell
from vehicles.models import Vehicle

pytestmark = pytest.mark.django_db(transaction=True)
WAIT_URL, REPORT_URL = "/api/agent/v1/wait", "/api/agent/v1/report"


def _request(url: str, key: str | None, body: bytes) -> HttpCommunicator:
    headers = [(b"content-type", b"application/json")]
    if key:
        headers.append((b"authorization", f"Bearer {key}".encode()))
    return HttpCommunicator(application, "POST", url, body=body, headers=headers)


async def wait(key: str | None, revision, timeout: float = 10.0) -> tuple[int, dict]:
    body = orjson.dumps({"revision": revision})
    answer = await _request(WAIT_URL, key, body).get_response(timeout=timeout)
    return answer["status"], orjson.loads(answer["body"])


async def revision_of(vehicle: Vehicle) -> int:
    return (await Vehicle.objects.aget(pk=vehicle.pk)).revision


async def farmer_says(world, body: dict) -> int:
    client = world.client(world.operator)
    answer = await sync_to_async(client.post)("/api/v1/tasks/", body, format="json")
    return answer.status_code


async def listening(vehicle_id: int, timeout_s: float = 10.0) -> None:
    """Until the doorbell holds a wait for this vehicle: it hears whatever comes next."""
    await wait_until_async(
        lambda: vehicle_id in doorbell._bells().waiting, timeout_s, "the wait to start listening"
    )


async def waiting(world, revision) -> asyncio.Task:
    """A wait that has started listening."""
    pending = asyncio.ensure_future(wait(world.robot_key, revision))
    await listening(world.robot.id)
    assert not pending.done(), "the doorbell answered before anything happened"
    return pending


async def test_an_agent_that_knows_no_revision_yet_learns_it_at_once(world):
    status, answer = await wait(world.robot_key, None)
    assert status == 200 and answer["revision"] == await revision_of(world.robot)
    assert answer["server_time"].endswith("Z")


async def test_the_farmers_stop_rings_the_waiting_vehicle_and_its_next_report_hears_it(world):
    before = await revision_of(world.robot)
    pending = await waiting(world, before)
    assert await farmer_says(world, {"vehicle": world.robot.id, "kind": "stop"}) == 200
    status, answer = await asyncio.wait_for(pending, 5)
    assert status == 200 and answer["revision"] == before + 1
    report = orjson.dumps(
        {
            "boot_id": "boot-0001",
            "samples": [
                {
                    "seq": 1,
                    "t": now_iso(),
                    "lat": 60.8707,
                    "lon": 10.6108,
                    "heading": 0.0,
                    "speed": 0.0,
                    "battery": 80.0,
                    "state": "idle",
                }
            ],
        }
    )
    heard = await _request(REPORT_URL, world.robot_key, report).get_response(timeout=5)
    assert orjson.loads(heard["body"])["stop"] is True


async def test_a_new_task_and_a_cancel_ring_too(world):
    pending = await waiting(world, await revision_of(world.robot))
    go = {"vehicle": world.robot.id, "kind": "go_to_field", "params": {"field_id": world.field.id}}
    assert await farmer_says(world, go) == 201
    status, answer = await asyncio.wait_for(pending, 5)
    assert status == 200 and answer["revision"] == await revision_of(world.robot)

    task = await world.robot.tasks.alast()
    pending = await waiting(world, answer["revision"])
    client = world.client(world.operator)
    cancelled = await sync_to_async(client.post)(f"/api/v1/tasks/{task.id}/cancel/")
    assert cancelled.status_code == 200
    status, after = await asyncio.wait_for(pending, 5)
    assert status == 200 and after["revision"] == answer["revision"] + 1


async def test_a_revision_the_agent_missed_is_answered_without_waiting(world):
    before = await revision_of(world.robot)
    assert await farmer_says(world, {"vehicle": world.robot.id, "kind": "stop"}) == 200
    status, answer = await wait(world.robot_key, before, timeout=3.0)  # a wait is 20 s
    assert status == 200 and answer["revision"] == before + 1


async def test_another_vehicles_command_does_not_ring_and_the_wait_ends_unchanged(
    world, monkeypatch
):
    monkeypatch.setattr(doorbell, "WAIT_S", 1.0)
    before = await revision_of(world.robot)
    started = time.monotonic()
    pending = await waiting(world, before)
    assert await farmer_says(world, {"vehicle": world.charger.id, "kind": "stop"}) == 200
    status, answer = await asyncio.wait_for(pending, 5)
    assert status == 200 and answer["revision"] == before
    assert time.monotonic() - started >= 0.9  # it waited its time; nothing woke it


async def test_an_agent_that_hangs_up_ends_its_wait_at_once(world):
    request = {
        "type": "http",
        "method": "POST",
        "path": WAIT_URL,
        "query_string": b"",
        "headers": [
            (b"authorization", f"Bearer {world.robot_key}".encode()),
            (b"content-type", b"application/json"),
        ],
    }
    call = ApplicationCommunicator(application, request)
    await call.send_input({"type": "http.request", "body": b'{"revision": null}'})
    await call.receive_output(5)  # the first answer: the revision, at once
    revision = await revision_of(world.robot)
    call = ApplicationCommunicator(application, request)
    await call.send_input({"type": "http.request", "body": orjson.dumps({"revision": revision})})
    await listening(world.robot.id)
    await call.send_input({"type": "http.disconnect"})
    await call.wait(timeout=3)  # not the 20 s the wait would take
    assert not doorbell._bells().waiting


async def test_a_second_wait_of_the_same_vehicle_answers_the_first(world):
    revision = await revision_of(world.robot)
    first = await waiting(world, revision)
    second = asyncio.ensure_future(wait(world.robot_key, revision))
    status, answer = await asyncio.wait_for(first, 5)
    assert status == 200 and answer["revision"] == revision and not second.done()
    await farmer_says(world, {"vehicle": world.robot.id, "kind": "stop"})
    assert (await asyncio.wait_for(second, 5))[1]["revision"] == revision + 1


async def test_without_the_channel_layer_a_wait_is_a_503_not_a_500(world, monkeypatch):
    monkeypatch.setattr(doorbell, "get_channel_layer", lambda: BrokenLayer())
    status, answer = await wait(world.robot_key, 0)
    assert status == 503 and "again" in answer["error"]


async def test_without_the_channel_layer_stop_all_still_stops_every_vehicle(world, monkeypatch):
    monkeypatch.setattr(live, "get_channel_layer", lambda: BrokenLayer())
    client = world.client(world.operator)
    answer = await sync_to_async(client.post)(f"/api/v1/farms/{world.farm_a.slug}/stop-all")
    assert answer.status_code == 200
    assert await Vehicle.objects.filter(farm=world.farm_a, stop_requested=False).acount() == 0


class BrokenLayer:
    """A channel layer whose server is away."""

    async def new_channel(self):
        raise ConnectionError("Redis is away")

    async def group_send(self, group, message):
        raise ConnectionError("Redis is away")


async def test_a_wait_needs_a_vehicle_key(world):
    for key in (None, "fk_not-a-key"):
        status, answer = await wait(key, None)
        assert status == 401 and "key" in answer["error"]


@pytest.mark.parametrize("revision", [-1, "3", 1.5, True, [1]])
async def test_a_revision_that_is_not_a_whole_number_is_a_400_naming_it(world, revision):
    status, answer = await wait(world.robot_key, revision)
    assert status == 400 and answer["problems"][0]["field"] == "revision"


@pytest.mark.parametrize(
    ("body", "field"), [(b"{not json", "body"), (b"[1]", "body"), (b"{}", "revision")]
)
async def test_a_body_that_is_not_a_wait_is_a_400_naming_what_is_wrong(world, body, field):
    answer = await _request(WAIT_URL, world.robot_key, body).get_response(timeout=5)
    assert answer["status"] == 400
    assert orjson.loads(answer["body"])["problems"][0]["field"] == field


async def test_a_body_over_a_kilobyte_is_a_413(world):
    body = orjson.dumps({"revision": 1, "padding": "x" * 2000})
    answer = await _request(WAIT_URL, world.robot_key, body).get_response(timeout=5)
    assert answer["status"] == 413
