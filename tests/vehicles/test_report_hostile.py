"""Hostile reports: every client error is a 400 (or 413/415) naming the sample and field,
never a 5xx that tells the agent to send the same thing again; nothing of a refused
batch is stored."""

import json

import orjson
import pytest

from tests.conftest import report_sample as sample
from vehicles.agent.validate import EXTRAS_MAX_BYTES, EXTRAS_MAX_DEPTH
from vehicles.models import TelemetrySample

URL = "/api/agent/v1/report"


def post(world, body, content_type: str = "application/json", key: str | None = None):
    raw = body if isinstance(body, bytes) else orjson.dumps(body)
    agent = world.agent(key or world.robot_key)
    return agent.post(URL, raw, content_type=content_type)


def python_json(body) -> bytes:
    """What Python's json writes (NaN and Infinity as bare words), as a buggy agent might."""
    return json.dumps(body).encode()


def named(response) -> set[tuple]:
    return {(p["sample"], p["field"]) for p in response.json()["problems"]}


def refused(response, *where: tuple) -> None:
    assert response.status_code == 400, response.content
    assert set(where) <= named(response), response.json()
    assert TelemetrySample.objects.count() == 0


def report_with(bad: dict) -> dict:
    return {"boot_id": "boot-0001", "samples": [sample(1), sample(2) | bad, sample(3)]}


@pytest.mark.parametrize(
    "extras, field",
    [
        ({"slot_error_m": float("nan")}, "extras.slot_error_m"),
        ({"u_cmd": float("inf")}, "extras.u_cmd"),
        ({"cross_track_m": float("-inf")}, "extras.cross_track_m"),
        ({"trace": [1.0, {"x": float("nan")}]}, "extras.trace[1].x"),
    ],
)
def test_nan_or_infinity_in_extras_is_a_400_naming_the_sample_and_field(world, extras, field):
    refused(post(world, python_json(report_with({"extras": extras}))), (1, field))


def test_a_number_too_large_for_a_double_is_a_400_naming_the_sample(world):
    body = orjson.dumps(report_with({"extras": {"x": 1.0}})).replace(b"1.0", b"1e400")
    refused(post(world, body), (1, "extras.x"))


def test_nan_in_a_sample_field_is_named_too(world):
    refused(post(world, python_json(report_with({"battery": float("nan")}))), (1, "battery"))


@pytest.mark.parametrize("seq", [2**63, 2**64, 10**30, -1, 1.5, "7", True, None])
def test_a_seq_that_is_not_a_64_bit_whole_number_of_0_or_more_is_a_400(world, seq):
    literal = str(seq).encode() if type(seq) is int else orjson.dumps(seq)  # 2**64 too
    one = orjson.dumps(sample(0)).replace(b'"seq":0', b'"seq":' + literal)
    body = b'{"boot_id": "boot-0001", "samples": [%s]}' % one
    refused(post(world, body), (0, "seq"))


def test_the_largest_seq_is_stored(world):
    response = post(world, {"boot_id": "boot-0001", "samples": [sample(2**63 - 1)]})
    assert response.status_code == 200 and response.json()["acked_seq"] == 2**63 - 1


@pytest.mark.parametrize(
    "t",
    [
        "0001-01-01T00:00:00+01:00",
        "9999-12-31T23:59:59-01:00",
        "2024-13-45T00:00:00Z",
        "2024-02-30T00:00:00Z",
        "9" * 10_000,
        "",
    ],
)
def test_a_time_that_cannot_be_a_moment_is_a_400_naming_t(world, t):
    refused(post(world, report_with({"t": t})), (1, "t"))


@pytest.mark.parametrize("depth", [1_100, 100_000])
def test_json_nested_deeper_than_the_parser_takes_is_a_400(world, depth):
    body = b'{"boot_id": "boot-0001", "samples": [], "x": ' + b"[" * depth + b"]" * depth + b"}"
    response = post(world, body)
    assert response.status_code == 400
    assert named(response) == {(None, "body")}


def nested(depth: int) -> dict:
    value: dict = {}
    for _ in range(depth - 1):
        value = {"a": value}
    return value


@pytest.mark.parametrize("depth", [EXTRAS_MAX_DEPTH + 1, 300, 1_000])
def test_extras_nested_deeper_than_the_limit_are_a_400_naming_the_sample(world, depth):
    deep = b'{"a":' * (depth - 1) + b"{}" + b"}" * (depth - 1)
    body = orjson.dumps(report_with({"extras": "DEEP"})).replace(b'"DEEP"', deep)
    refused(post(world, body), (1, "extras"))


def test_extras_at_the_depth_limit_are_stored(world):
    response = post(world, {"boot_id": "boot-0001", "samples": [sample(1, extras=nested(4))]})
    assert response.status_code == 200


@pytest.mark.parametrize("size", [EXTRAS_MAX_BYTES + 1, 1024 * 1024])
def test_extras_larger_than_the_limit_are_a_400_naming_the_sample(world, size):
    refused(post(world, report_with({"extras": {"note": "x" * size}})), (1, "extras"))


def test_many_large_samples_are_refused_each_by_name(world):
    big = {"extras": {"note": "x" * EXTRAS_MAX_BYTES}}
    body = {"boot_id": "boot-0001", "samples": [sample(n) | big for n in range(100)]}
    response = post(world, body)
    refused(response, *((n, "extras") for n in range(100)))


@pytest.mark.parametrize(
    "bad, where",
    [
        ({"state": "idle\x00"}, (1, "state")),
        ({"extras": {"fix": "rtk\x00"}}, (1, "extras")),
        ({"extras": {"\x00": 1}}, (1, "extras")),
    ],
)
def test_a_nul_character_is_a_400_not_a_database_error(world, bad, where):
    refused(post(world, report_with(bad)), where)


def test_every_bad_sample_of_a_batch_is_named_and_nothing_is_stored(world):
    samples = [sample(n) for n in range(6)]
    samples[1]["lat"] = 91.0
    samples[3]["extras"] = {"x": float("nan")}
    samples[4]["seq"] = 2**63
    body = python_json({"boot_id": "boot-0001", "samples": samples})
    response = post(world, body)
    refused(response, (1, "lat"), (3, "extras.x"), (4, "seq"))
    assert {p["sample"] for p in response.json()["problems"]} == {1, 3, 4}


@pytest.mark.parametrize(
    "content_type",
    [
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data; boundary=x",
        "application/xml",
    ],
)
def test_the_report_takes_json_only(world, content_type):
    response = post(world, {"boot_id": "boot-0001", "samples": [sample(1)]}, content_type)
    assert response.status_code == 415
    assert "application/json" in response.json()["error"]
    assert TelemetrySample.objects.count() == 0


def test_json_with_a_charset_is_json(world):
    body = {"boot_id": "boot-0001", "samples": [sample(1)]}
    assert post(world, body, "application/json; charset=utf-8").status_code == 200


def test_a_bad_key_is_401_whatever_the_content_type(world):
    response = post(world, b"a=b", "application/x-www-form-urlencoded", key="fk_nobody")
    assert response.status_code == 401


@pytest.mark.parametrize(
    "m2m",
    [
        {"host": "127.0.0.1", "port": True},
        {"host": "127.0.0.1", "port": "47001"},
        {"host": "127.0.0.1", "port": 47001.0},
        {"host": "127.0.0.1", "port": 0},
        {"host": "127.0.0.1", "port": 65536},
        {"host": "127.0.0.1\x00", "port": 47001},
        {"host": "a host", "port": 47001},
        "127.0.0.1:47001",
    ],
)
def test_an_m2m_endpoint_needs_a_host_and_an_integer_port(world, m2m):
    response = post(world, {"boot_id": "boot-0001", "samples": [], "m2m": m2m})
    assert response.status_code == 400 and named(response) == {(None, "m2m")}
    world.robot.refresh_from_db()
    assert world.robot.m2m_port is None


@pytest.mark.parametrize(
    "status",
    [
        {"task_id": 2**63, "revision": 1, "status": "running"},
        {"task_id": 1, "revision": -1, "status": "running"},
        {"task_id": True, "revision": 1, "status": "running"},
        {"task_id": 1, "revision": 1, "status": "running", "progress": True},
        {"task_id": 1, "revision": 1, "status": "running", "message": "half\x00way"},
        {"task_id": 1, "revision": 1, "status": "running", "message": 12},
    ],
)
def test_a_task_status_out_of_range_is_a_400_naming_it(world, status):
    response = post(world, {"boot_id": "boot-0001", "samples": [], "task_status": [status]})
    assert response.status_code == 400 and named(response) == {(None, "task_status[0]")}


def test_a_report_of_set_aside_samples_becomes_an_event_the_farmer_sees(world):
    notice = {"boot_id": "boot-0001", "seq": 17, "reason": "extras.x: must be a finite number"}
    response = post(world, {"boot_id": "boot-0001", "samples": [], "set_aside": [notice]})
    assert response.status_code == 200
    events = world.client(world.viewer).get("/api/v1/events/").json()["results"]
    event = next(e for e in events if e["kind"] == "samples_set_aside")
    assert event["vehicle"] == world.robot.id
    assert "17" in event["message"] and "finite" in event["message"]


@pytest.mark.parametrize(
    "set_aside",
    [
        "three",
        [{"boot_id": "boot-0001", "seq": "x", "reason": "r"}],
        [{"boot_id": "boot-0001", "seq": 1, "reason": "r\x00"}],
        [{"boot_id": "boot-0001", "seq": 1, "reason": "r"}] * 51,
    ],
)
def test_a_malformed_set_aside_notice_is_a_400_naming_it(world, set_aside):
    response = post(world, {"boot_id": "boot-0001", "samples": [], "set_aside": set_aside})
    assert response.status_code == 400 and named(response) == {(None, "set_aside")}
