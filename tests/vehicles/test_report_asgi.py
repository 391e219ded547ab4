"""The lean ASGI route for reports answers exactly as the Django view (fleet.asgi)."""

import orjson
import pytest
from channels.testing import HttpCommunicator

from fleet.asgi import application
from tests.conftest import report_sample as sample
from vehicles.models import TelemetrySample

pytestmark = pytest.mark.django_db(transaction=True)
URL = "/api/agent/v1/report"


async def post(key: str | None, body: bytes) -> tuple[int, dict, dict]:
    headers = [(b"content-type", b"application/json")]
    if key:
        headers.append((b"authorization", f"Bearer {key}".encode()))
    answer = await HttpCommunicator(
        application, "POST", URL, body=body, headers=headers
    ).get_response(timeout=10)
    return answer["status"], orjson.loads(answer["body"]), dict(answer["headers"])


async def test_it_stores_a_report_and_answers_with_the_protocol(world):
    body = orjson.dumps({"boot_id": "boot-0001", "samples": [sample(1), sample(2)]})
    status, answer, _ = await post(world.robot_key, body)
    assert status == 200 and answer["acked_seq"] == 2 and answer["stop"] is False
    assert await TelemetrySample.objects.filter(vehicle=world.robot).acount() == 2


async def test_a_bad_key_is_401_with_the_bearer_challenge(world):
    status, answer, headers = await post("fk_wrong", b"{}")
    assert status == 401 and "key" in answer["error"]
    assert headers[b"www-authenticate"] == b"Bearer"


async def test_a_bad_sample_is_a_400_naming_it_and_nothing_is_stored(world):
    body = orjson.dumps({"boot_id": "boot-0001", "samples": [sample(1), sample(2, lat=91)]})
    status, answer, _ = await post(world.robot_key, body)
    assert status == 400
    assert answer["problems"][0] | {"message": ""} == {"sample": 1, "field": "lat", "message": ""}
    assert await TelemetrySample.objects.acount() == 0


async def test_other_paths_still_go_to_django(world):
    answer = await HttpCommunicator(
        application, "GET", "/api/v1/farms/", headers=[(b"host", b"testserver")]
    ).get_response(timeout=10)
    assert answer["status"] == 403  # Django REST framework's answer to an anonymous caller


@pytest.mark.parametrize("path", [URL, "/api/agent/v1/wait"])
@pytest.mark.parametrize(
    "content_type", [b"text/plain", b"application/x-www-form-urlencoded", None]
)
async def test_the_lean_routes_take_json_only(world, path, content_type):
    headers = [(b"authorization", f"Bearer {world.robot_key}".encode())]
    if content_type is not None:
        headers.append((b"content-type", content_type))
    body = orjson.dumps({"boot_id": "boot-0001", "samples": [sample(1)], "revision": None})
    answer = await HttpCommunicator(
        application, "POST", path, body=body, headers=headers
    ).get_response(timeout=10)
    assert answer["status"] == 415
    assert b"application/json" in answer["body"]
    assert await TelemetrySample.objects.acount() == 0


async def test_nan_in_extras_through_the_lean_route_is_a_400_naming_it(world):
    body = b'{"boot_id": "boot-0001", "samples": [%s]}' % orjson.dumps(
        sample(1, extras={"x": 1.5})
    ).replace(b"1.5", b"NaN")
    status, answer, _ = await post(world.robot_key, body)
    assert status == 400
    assert {"sample": 0, "field": "extras.x"} in [
        {k: p[k] for k in ("sample", "field")} for p in answer["problems"]
    ]
    assert await TelemetrySample.objects.acount() == 0
