"""The live map's websocket on the real server (Daphne in its own process): a path that
is no farm's map is refused at the handshake (not a 500), a frame that is not JSON gets
an error answer, and an oversized one a clean close with a 4xxx code (not 1011)."""

import asyncio
import json

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from tests.integration.test_services_redis_postgres import run_in_own_loop

pytestmark = pytest.mark.integration


def session(fleet_server) -> dict[str, str]:
    farmer = fleet_server.farmer()
    cookie = farmer.client.cookies["sessionid"]
    farmer.close()
    return {"Cookie": f"sessionid={cookie}"}


async def handshake_status(url: str, origin: str, headers: dict[str, str]) -> int:
    try:
        async with connect(url, origin=origin, additional_headers=headers):
            return 101
    except InvalidStatus as refused:
        return refused.response.status_code


def test_a_path_that_is_no_farms_map_is_refused_at_the_handshake(fleet_server):
    headers = session(fleet_server)
    base = f"ws://127.0.0.1:{fleet_server.port}"
    for path in ("/ws/farms/apelsvoll/live/../live/", "/ws/nowhere/", "/ws/farms/apelsvoll/"):
        status = run_in_own_loop(handshake_status(base + path, fleet_server.url, headers))
        assert status == 403, path
    ok = run_in_own_loop(
        handshake_status(base + "/ws/farms/apelsvoll/live/", fleet_server.url, headers)
    )
    assert ok == 101
    assert "Traceback" not in fleet_server.log_path.read_text()


async def frames(url: str, origin: str, headers: dict[str, str]) -> tuple[dict, dict, int]:
    async with connect(url, origin=origin, additional_headers=headers) as socket:
        await asyncio.wait_for(socket.recv(), 10)  # the snapshot
        await socket.send("this is not json")
        error = json.loads(await asyncio.wait_for(socket.recv(), 10))
        await socket.send(json.dumps({"type": "ping"}))
        pong = json.loads(await asyncio.wait_for(socket.recv(), 10))
        await socket.send("x" * 100_000)
        try:
            while True:
                await asyncio.wait_for(socket.recv(), 10)
        except ConnectionClosed as closed:
            return error, pong, closed.rcvd.code if closed.rcvd else 0


def test_bad_frames_get_an_error_or_a_clean_close(fleet_server):
    url = f"ws://127.0.0.1:{fleet_server.port}/ws/farms/apelsvoll/live/"
    error, pong, code = run_in_own_loop(frames(url, fleet_server.url, session(fleet_server)))
    assert error["type"] == "error" and pong["type"] == "pong"
    assert code == 4413
    assert "Traceback" not in fleet_server.log_path.read_text()
