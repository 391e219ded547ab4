"""A sample the link cannot send never blocks the ones behind it: a sample it cannot
encode, or one the server refuses with a 400, is set aside with its reason (kept on
disk, counted, told to the server as an event) and the rest flow on. Only a server
failure (5xx) or a network failure is tried again, with back-off and jitter."""

import json
import random
import sqlite3

import pytest

from agents.clock import VirtualClock
from agents.link import Backoff, Link, SampleBuffer
from tests.agents.fake_server import FakeFleetServer
from tests.agents.test_link import sample
from tests.waiting import wait_until


@pytest.fixture
def links(tmp_path):
    opened: list[Link] = []

    def make(server: FakeFleetServer, path: str = "buffer.sqlite3", **kwargs) -> Link:
        buffer = SampleBuffer(str(tmp_path / path))
        link = Link(server.url, server.key, VirtualClock(), buffer=buffer, doorbell=False, **kwargs)
        opened.append(link.start())
        return link

    yield make
    for link in opened:
        link.close()


def poisoned(i: int) -> dict:
    return sample(i) | {"extras": {"i": i, "slot_error_m": float("nan")}}


def delivered(server: FakeFleetServer) -> list[int]:
    return sorted(s["extras"]["i"] for s in server.samples_in_order())


def test_a_sample_the_agent_cannot_encode_is_set_aside_and_the_rest_flow_on(fake_server, links):
    link = links(fake_server)
    for i in range(10):
        link.submit(poisoned(i) if i == 3 else sample(i))
    wait_until(lambda: len(fake_server.samples) == 9 and link.buffer.count() == 0)
    assert delivered(fake_server) == [0, 1, 2, 4, 5, 6, 7, 8, 9]
    assert link.stats.set_aside == 1 and link.buffer.set_aside_count() == 1
    kept = link.buffer.set_aside_samples()
    assert [k["seq"] for k in kept] == [3] and "extras.slot_error_m" in kept[0]["reason"]
    assert "NaN" in kept[0]["body"]  # kept on disk as it was
    wait_until(lambda: len(fake_server.set_aside) == 1)
    assert fake_server.set_aside[0] == {
        "boot_id": link.boot_id,
        "seq": 3,
        "reason": kept[0]["reason"],
    }


def refuse_when(predicate, field: str = "extras", message: str = "must be refused"):
    def refuse(body: dict) -> list[dict]:
        return [
            {"sample": n, "field": field, "message": message}
            for n, s in enumerate(body["samples"])
            if predicate(s)
        ]

    return refuse


def test_a_sample_the_server_refuses_is_set_aside_with_its_reason_and_the_batch_goes_again(
    fake_server, links
):
    fake_server.refuse = refuse_when(lambda s: s["extras"]["i"] in (2, 5), "lat", "too far north")
    fake_server.go_away()
    link = links(fake_server)
    for i in range(8):
        link.submit(sample(i))
    wait_until(lambda: link.stats.posts_failed >= 1)
    fake_server.start()  # one batch of all eight, two of them bad
    wait_until(lambda: len(fake_server.samples) == 6 and link.buffer.count() == 0)
    assert delivered(fake_server) == [0, 1, 3, 4, 6, 7]  # none of the good ones lost
    reasons = {k["seq"]: k["reason"] for k in link.buffer.set_aside_samples()}
    assert reasons == {2: "lat: too far north", 5: "lat: too far north"}
    wait_until(lambda: {n["seq"] for n in fake_server.set_aside} == {2, 5})
    assert fake_server.duplicates == 0


def test_a_refusal_that_names_no_sample_is_narrowed_down_to_the_one_that_causes_it(
    fake_server, links
):
    # As a body nested past the server's parser: the 400 cannot say which sample.
    def refuse(body: dict) -> list[dict]:
        bad = any(s["extras"].get("deep") for s in body["samples"])
        return [{"sample": None, "field": "body", "message": "not JSON: depth"}] if bad else []

    fake_server.refuse = refuse
    fake_server.go_away()
    link = links(fake_server)
    for i in range(40):
        link.submit(sample(i) | {"extras": {"i": i, "deep": i == 29}})
    wait_until(lambda: link.stats.posts_failed >= 1)
    fake_server.start()
    wait_until(lambda: len(fake_server.samples) == 39 and link.buffer.count() == 0, 20)
    assert 29 not in delivered(fake_server)
    assert [k["seq"] for k in link.buffer.set_aside_samples()] == [29]
    assert fake_server.refused <= 12  # halving, not one post per sample
    link.submit(sample(40))  # back to full batches
    wait_until(lambda: len(fake_server.samples) == 40)


def test_a_bad_sample_left_in_the_buffer_by_an_earlier_run_does_not_block_either(
    fake_server, links, tmp_path
):
    path = tmp_path / "old.sqlite3"
    SampleBuffer(str(path)).close()
    with sqlite3.connect(path) as db:  # as an older agent wrote it: Python's json, NaN and all
        for i in range(5):
            body = json.dumps({**(poisoned(i) if i == 1 else sample(i)), "seq": i})
            db.execute(
                "INSERT INTO sample (boot_id, seq, body) VALUES (?, ?, ?)", ("boot-old-1", i, body)
            )
        db.execute("INSERT INTO sample (boot_id, seq, body) VALUES ('boot-old-1', 5, '{not')")
    link = links(fake_server, path="old.sqlite3")
    link.submit(sample(100))
    wait_until(lambda: len(fake_server.samples) == 5 and link.buffer.count() == 0)
    assert delivered(fake_server) == [0, 2, 3, 4, 100]
    assert sorted(k["seq"] for k in link.buffer.set_aside_samples()) == [1, 5]


def test_set_aside_samples_are_kept_across_a_restart_and_told_once(fake_server, tmp_path):
    fake_server.refuse = refuse_when(lambda s: s["extras"]["i"] == 0)
    path = str(tmp_path / "b.sqlite3")
    first = Link(fake_server.url, fake_server.key, VirtualClock(), buffer=SampleBuffer(path))
    first.start()
    try:
        first.submit(sample(0))
        first.submit(sample(1))
        wait_until(lambda: len(fake_server.samples) == 1 and len(fake_server.set_aside) == 1)
    finally:
        first.close()
    second = Link(fake_server.url, fake_server.key, VirtualClock(), buffer=SampleBuffer(path))
    second.start()
    try:
        second.submit(sample(2))
        wait_until(lambda: len(fake_server.samples) == 2)
        assert second.buffer.set_aside_count() == 1
        assert len(fake_server.set_aside) == 1  # not told again
    finally:
        second.close()


def test_a_refused_task_status_is_dropped_and_reports_go_on(fake_server, links):
    def refuse(body: dict) -> list[dict]:
        return [
            {"sample": None, "field": f"task_status[{n}]", "message": "no such task"}
            for n, status in enumerate(body["task_status"])
            if status["task_id"] == 7
        ]

    fake_server.refuse = refuse
    link = links(fake_server)
    link.report_task_status(7, 1, "running", 0.5)
    link.report_task_status(8, 1, "succeeded", 1.0)
    link.submit(sample(0))
    wait_until(lambda: len(fake_server.samples) == 1)
    assert [s["task_id"] for s in fake_server.task_status] == [8]


def test_a_refused_m2m_endpoint_is_no_longer_sent(fake_server, links):
    refusals = [[{"sample": None, "field": "m2m", "message": "must be {host, port}"}]]
    fake_server.refuse = lambda body: refusals.pop() if refusals else []
    link = links(fake_server, m2m_endpoint={"host": "a host", "port": 1})
    link.submit(sample(0))
    wait_until(lambda: len(fake_server.samples) == 1)
    assert "m2m" not in fake_server.reports[-1] and link.m2m_endpoint is None


def test_a_server_failure_keeps_the_sample_and_sets_nothing_aside(fake_server, links):
    fake_server.failures = [500, 503]
    link = links(fake_server)
    link.submit(sample(0))
    wait_until(lambda: len(fake_server.samples) == 1)
    assert link.stats.posts_failed == 2 and link.buffer.set_aside_count() == 0


def test_back_off_has_jitter_within_its_doubling_steps():
    random.seed(16)
    delays = [Backoff(first_s=0.2, max_s=2.0).fail() for _ in range(50)]
    assert all(0.1 <= d <= 0.2 for d in delays) and len(set(delays)) > 40  # agents spread out
    backoff = Backoff(first_s=0.2, max_s=2.0)
    steps = [backoff.fail() for _ in range(6)]
    for step, ceiling in zip(steps, [0.2, 0.4, 0.8, 1.6, 2.0, 2.0], strict=True):
        assert ceiling / 2 <= step <= ceiling
