"""Reports written in groups by the server's writer thread (vehicles/agent/writer.py).

These run the real writer thread with its own database connection, as the
server does, so they need committed data (transaction=True).
"""

import asyncio
import threading

import orjson
import pytest
from channels.testing import HttpCommunicator
from django.db import OperationalError, connection

from fleet.asgi import application
from tests.conftest import now_iso
from tests.waiting import wait_until_async
from vehicles.agent.writer import ReportWriter
from vehicles.models import Event, EventKind, TelemetrySample

pytestmark = pytest.mark.django_db(transaction=True)
URL = "/api/agent/v1/report"


async def post(key: str, body: dict) -> tuple[int, dict]:
    headers = [(b"content-type", b"application/json"), (b"authorization", f"Bearer {key}".encode())]
    answer = await HttpCommunicator(
        application, "POST", URL, body=orjson.dumps(body), headers=headers
    ).get_response(timeout=10)
    return answer["status"], orjson.loads(answer["body"])


def report(boot_id: str, *seqs: int) -> dict:
    return {
        "boot_id": boot_id,
        "samples": [
            {
                "seq": seq,
                "t": now_iso(),
                "lat": 60.8707,
                "lon": 10.6108,
                "heading": 90.0,
                "speed": 1.0,
                "battery": 80.0,
                "state": "idle",
            }
            for seq in seqs
        ],
    }


async def test_concurrent_reports_of_several_vehicles_are_all_stored(world):
    sends = [
        post(key, report(f"boot-{name}", *range(seq * 5, seq * 5 + 5)))
        for seq in range(8)
        for name, key in (("robot", world.robot_key), ("tractor", world.tractor_key))
    ]
    sends.append(post("fk_not_a_key", report("boot-nobody", 1)))
    answers = await asyncio.gather(*sends)
    assert [status for status, _ in answers] == [200] * 16 + [401]
    for vehicle in (world.robot, world.tractor):
        stored = TelemetrySample.objects.filter(vehicle=vehicle).values_list("seq", flat=True)
        assert sorted(await asyncio.to_thread(list, stored)) == list(range(40))
    robot_acks = [a["acked_seq"] for status, a in answers[0:16:2]]
    assert max(robot_acks) == 39


async def test_a_report_that_fails_is_rolled_back_alone_and_the_group_commits(world):
    writer = ReportWriter(sqlite=connection.vendor == "sqlite")
    gate, holding = threading.Event(), threading.Event()

    def note(text: str, fail: bool = False):
        holding.set()
        gate.wait(10)  # the first job holds the writer so that the others form one group
        Event.objects.create(farm_id=world.farm_a.id, kind=EventKind.TASK_FAILED, message=text)
        if fail:
            raise ValueError(f"{text} went wrong")
        return text

    first = asyncio.ensure_future(writer.run(note, "first"))
    assert await asyncio.to_thread(holding.wait, 10), "the first job never started"
    rest = [
        asyncio.ensure_future(writer.run(note, name, name == "bad")) for name in ("a", "bad", "b")
    ]
    await wait_until_async(lambda: writer.jobs.qsize() == 3, what="the others queued behind it")
    gate.set()
    assert await first == "first"
    outcomes = await asyncio.gather(*rest, return_exceptions=True)
    assert writer.groups_written == 2  # the first alone, then the other three as one group
    assert outcomes[0] == "a" and outcomes[2] == "b"
    assert isinstance(outcomes[1], ValueError) and "bad went wrong" in str(outcomes[1])
    notes = Event.objects.filter(kind=EventKind.TASK_FAILED).values_list("message", flat=True)
    texts = await asyncio.to_thread(lambda: sorted(notes))
    assert texts == ["a", "b", "first"]


async def test_a_database_failure_is_a_503_that_asks_to_send_again(world, monkeypatch):
    def locked(*args, **kwargs):
        raise OperationalError("database is locked")

    monkeypatch.setattr("vehicles.agent.views.ingest_for_key", locked)
    status, answer = await post(world.robot_key, report("boot-0001", 1))
    assert status == 503 and "send it again" in answer["error"]


async def test_the_writer_answers_and_carries_on_when_its_lock_file_fails(world):
    writer = ReportWriter(sqlite=connection.vendor == "sqlite")

    class FailsOnce:  # the disk under the lock file, at the edge of the world
        calls = 0

        def __enter__(self):
            FailsOnce.calls += 1
            if FailsOnce.calls == 1:
                raise OSError("no space left on device")

        def __exit__(self, *exc):
            return None

        def release(self):
            return None

    writer.turn = FailsOnce()
    with pytest.raises(OSError, match="no space"):
        await asyncio.wait_for(writer.run(lambda: "lost"), 5)
    assert await asyncio.wait_for(writer.run(lambda: "stored"), 5) == "stored"
