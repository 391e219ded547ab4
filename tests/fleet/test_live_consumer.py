"""The live map's websocket against the real ASGI application (fleet.asgi).

Login and membership are checked in connect; one farm's messages never reach
another farm's sockets; position updates are coalesced per vehicle without
delaying the first one.
"""

import asyncio
import json
import time

import pytest
from asgiref.sync import sync_to_async
from channels.layers import get_channel_layer
from channels.testing import HttpCommunicator, WebsocketCommunicator
from django.test import Client

from fleet.asgi import application
from fleet.consumers import LiveConsumer
from fleet.live import NO_CHANNEL_LAYER, farm_group, send_soon
from tests.conftest import FARM_A_LAT, FARM_A_LON, now_iso

pytestmark = pytest.mark.django_db(transaction=True)
ORIGIN = (b"origin", b"http://testserver")


@pytest.fixture
def cookies(world):
    """Session cookie headers per persona, as a logged-in browser would send them."""
    headers = {}
    for name in ("owner", "viewer", "outsider"):
        client = Client()
        client.force_login(getattr(world, name))
        headers[name] = (b"cookie", f"sessionid={client.cookies['sessionid'].value}".encode())
    return headers


@pytest.fixture
async def sockets():
    """Open sockets for a test; every one is disconnected at the end whatever happened."""
    opened = []

    async def connect(slug: str, cookie=None) -> tuple[WebsocketCommunicator, bool, int]:
        headers = [ORIGIN] + ([cookie] if cookie else [])
        communicator = WebsocketCommunicator(
            application, f"/ws/farms/{slug}/live/", headers=headers
        )
        opened.append(communicator)
        connected, code = await communicator.connect()
        return communicator, connected, code

    yield connect
    for communicator in opened:
        await communicator.disconnect(timeout=5)


async def connected_with_snapshot(sockets, slug, cookie) -> tuple[WebsocketCommunicator, dict]:
    socket, connected, _ = await sockets(slug, cookie)
    assert connected
    snapshot = await socket.receive_json_from(timeout=5)
    assert snapshot["type"] == "snapshot"
    return socket, snapshot


async def messages_of_next_frame(socket, timeout: float = 5) -> list[dict]:
    """The live messages of the next frame (the feed sends them in batches)."""
    frame = await socket.receive_json_from(timeout=timeout)
    assert frame["type"] == "batch" and frame["server_time"].endswith("Z")
    return frame["messages"]


async def messages_until(socket, count: int, timeout: float = 5) -> list[dict]:
    received: list[dict] = []
    while len(received) < count:
        received += await messages_of_next_frame(socket, timeout)
    return received


async def report(key: str, boot: str, seq: int, lat: float, lon: float) -> None:
    """An agent's report through the real HTTP stack, as a vehicle sends it."""
    body = {
        "boot_id": boot,
        "samples": [
            {
                "seq": seq,
                "t": now_iso(),
                "lat": lat,
                "lon": lon,
                "heading": 90.0,
                "speed": 1.0,
                "battery": 70.0,
                "state": "idle",
            }
        ],
    }
    http = HttpCommunicator(
        application,
        "POST",
        "/api/agent/v1/report",
        body=json.dumps(body).encode(),
        headers=[
            (b"host", b"testserver"),
            (b"authorization", f"Bearer {key}".encode()),
            (b"content-type", b"application/json"),
        ],
    )
    answer = await http.get_response(timeout=5)
    assert answer["status"] == 200, answer["body"]


def vehicle_message(vehicle_id: int, lat: float) -> dict:
    return {
        "type": "farm.message",
        "kind": "vehicle",
        "payload": {"id": vehicle_id, "name": "Alsvinn", "lat": lat, "lon": FARM_A_LON},
    }


async def test_an_anonymous_socket_is_refused(world, sockets):
    _, connected, code = await sockets("farm-a")
    assert not connected
    assert code == 4403


async def test_a_member_of_another_farm_is_refused(world, cookies, sockets):
    _, connected, _ = await sockets("farm-a", cookies["outsider"])
    assert not connected


async def test_an_unknown_farm_is_refused(world, cookies, sockets):
    _, connected, _ = await sockets("no-such-farm", cookies["owner"])
    assert not connected


async def test_a_socket_from_a_foreign_site_is_refused(world, cookies):
    communicator = WebsocketCommunicator(
        application,
        "/ws/farms/farm-a/live/",
        headers=[(b"origin", b"http://evil.example"), cookies["owner"]],
    )
    connected, _ = await communicator.connect()
    await communicator.disconnect(timeout=5)
    assert not connected


async def test_a_member_gets_a_snapshot_of_only_their_farm(world, cookies, sockets):
    _, snapshot = await connected_with_snapshot(sockets, "farm-a", cookies["viewer"])
    assert {v["name"] for v in snapshot["vehicles"]} == {"Alsvinn", "Arvaker", "ACS"}
    alsvinn = next(v for v in snapshot["vehicles"] if v["name"] == "Alsvinn")
    assert alsvinn["commands"] == [
        "go_to_field",
        "follow_leader",
        "follow_waypoints",
        "go_to_charging_station",
        "stop",
    ]
    assert snapshot["server_time"].endswith("Z")
    assert snapshot["offline_after"] == 5.0
    assert snapshot["tasks"] == [] and snapshot["events"] == []


async def test_messages_of_farm_b_never_reach_farm_a(world, cookies, sockets):
    socket_a, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    socket_b, _ = await connected_with_snapshot(sockets, "farm-b", cookies["outsider"])
    await report(world.robot_b_key, "boot-farm-b", 1, 59.66, 10.78)
    seen_by_b = await messages_of_next_frame(socket_b)
    assert [(m["type"], m["name"]) for m in seen_by_b] == [("vehicle", "Robbie")]
    await report(world.robot_key, "boot-farm-a", 1, FARM_A_LAT, FARM_A_LON + 0.001)
    seen_by_a = await messages_of_next_frame(socket_a)
    while not await socket_a.receive_nothing(timeout=0.3):
        seen_by_a += await messages_of_next_frame(socket_a)
    assert {m.get("name") for m in seen_by_a if m["type"] == "vehicle"} == {"Alsvinn"}
    assert all(m.get("vehicle") != world.robot_b.id for m in seen_by_a)


async def test_every_browser_of_the_farm_gets_the_same_frames(world, cookies, sockets):
    owner, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    viewer, _ = await connected_with_snapshot(sockets, "farm-a", cookies["viewer"])
    await report(world.robot_key, "boot-farm-a", 1, FARM_A_LAT, FARM_A_LON + 0.001)
    frames = [await owner.receive_from(timeout=5), await viewer.receive_from(timeout=5)]
    assert frames[0] == frames[1] and "Alsvinn" in frames[0]


async def test_a_browser_joining_after_the_others_left_still_hears_the_farm(
    world, cookies, sockets
):
    first, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    await first.disconnect(timeout=5)
    again, _ = await connected_with_snapshot(sockets, "farm-a", cookies["viewer"])
    await report(world.robot_key, "boot-farm-a", 1, FARM_A_LAT, FARM_A_LON + 0.002)
    assert [m["name"] for m in await messages_of_next_frame(again)] == ["Alsvinn"]


async def test_a_burst_of_positions_is_coalesced_and_the_newest_wins(
    world, cookies, sockets, settings
):
    # The interval is long enough for the whole burst to pass through Redis within it
    # on a busy machine; the figures are about the order, not the speed.
    settings.LIVE_MIN_INTERVAL = 2.0
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    layer = get_channel_layer()
    for step in range(10):
        await layer.group_send(
            farm_group(world.farm_a.id), vehicle_message(world.robot.id, 60.0 + step)
        )
    # The first goes out at once: well before the interval is over.
    first = await messages_of_next_frame(socket, timeout=1.0)
    assert [m["lat"] for m in first] == [60.0]
    newest = await messages_of_next_frame(socket, timeout=5)
    assert [m["lat"] for m in newest] == [69.0], "the newest position, not a stale one"
    assert await socket.receive_nothing(timeout=2.5), "nothing stale after the newest"


async def test_coalescing_is_per_vehicle_and_leaves_other_messages_alone(
    world, cookies, sockets, settings
):
    settings.LIVE_MIN_INTERVAL = 5.0
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    layer = get_channel_layer()
    group = farm_group(world.farm_a.id)
    await layer.group_send(group, vehicle_message(world.robot.id, 61.0))
    await layer.group_send(group, vehicle_message(world.tractor.id, 62.0))
    for event_id in (1, 2):
        await layer.group_send(
            group,
            {"type": "farm.message", "kind": "event", "payload": {"id": event_id, "kind": "stop"}},
        )
    # All four within the interval: none of them waited for it.
    received = await messages_until(socket, 4, timeout=4)
    assert [(m["type"], m["id"]) for m in received] == [
        ("vehicle", world.robot.id),
        ("vehicle", world.tractor.id),
        ("event", 1),
        ("event", 2),
    ]


async def test_report_groups_of_one_turn_of_the_loop_go_to_the_layer_as_one_message(world):
    """With Redis every layer message costs round trips; the writers' groups of one
    turn of the event loop go out together, and other groups' messages apart."""
    layer = get_channel_layer()
    channel = await layer.new_channel()
    await layer.group_add(farm_group(world.farm_a.id), channel)
    group_a, group_b = farm_group(world.farm_a.id), farm_group(world.farm_b.id)
    send_soon([(group_a, vehicle_message(world.robot.id, 61.0))])
    send_soon(
        [
            (group_a, vehicle_message(world.tractor.id, 62.0)),
            (group_b, vehicle_message(world.robot_b.id, 63.0)),
        ]
    )
    message = await asyncio.wait_for(layer.receive(channel), 2)
    assert message["type"] == "farm.batch"
    assert [item["payload"]["lat"] for item in message["items"]] == [61.0, 62.0]
    with pytest.raises(TimeoutError):  # farm B's went to farm B only
        await asyncio.wait_for(layer.receive(channel), 0.3)


async def test_messages_sent_together_reach_the_browser_each_in_its_place(world, cookies, sockets):
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    items = [vehicle_message(world.robot.id, 61.0), vehicle_message(world.tractor.id, 62.0)]
    await get_channel_layer().group_send(
        farm_group(world.farm_a.id), {"type": "farm.batch", "items": items}
    )
    received = await messages_until(socket, 2)
    assert [(m["id"], m["lat"]) for m in received] == [
        (world.robot.id, 61.0),
        (world.tractor.id, 62.0),
    ]


def test_a_browser_that_falls_behind_is_sent_a_snapshot_not_the_backlog():
    from fleet.consumers import MAX_BACKLOG, LiveConsumer

    browser = LiveConsumer()
    browser.outbox, browser.resync, browser.ready, browser.sender = [], False, False, None
    for n in range(MAX_BACKLOG + 5):
        browser.offer(f"frame {n}")
    assert browser.resync and len(browser.outbox) < MAX_BACKLOG


async def test_a_ping_is_answered_with_the_server_clock(world, cookies, sockets):
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    await socket.send_json_to({"type": "ping"})
    pong = await socket.receive_json_from(timeout=10)
    assert pong["type"] == "pong" and pong["server_time"].endswith("Z")


async def test_a_member_removed_from_the_farm_loses_the_live_view_at_the_next_ping(
    world, cookies, sockets
):
    from fleet.models import Membership

    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["viewer"])
    await sync_to_async(Membership.objects.filter(user=world.viewer).delete)()
    await socket.send_json_to({"type": "ping"})
    closed = await socket.receive_output(timeout=5)
    assert closed == {"type": "websocket.close", "code": 4403}


async def test_a_command_reaches_the_farm_as_task_and_vehicle_messages(world, cookies, sockets):
    from tasks.services import dispatch

    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    await sync_to_async(dispatch)(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    kinds = [m["type"] for m in await messages_until(socket, 2)]
    assert sorted(kinds) == ["task", "vehicle"]


async def test_a_map_left_open_for_longer_than_the_layer_keeps_groups_stays_live(
    world, cookies, sockets, monkeypatch
):
    # The channel layers forget a group's members after a day; the feed joins again
    # before that. Here a "day" is 1 s and the feed rejoins every 0.3 s.
    layer = get_channel_layer()
    if not hasattr(layer, "group_expiry"):
        pytest.skip("this channel layer keeps no group expiry to shorten")
    monkeypatch.setattr(layer, "group_expiry", 1)
    monkeypatch.setattr("fleet.live.REJOIN_S", 0.3)
    joins: list[float] = []
    group_add = layer.group_add

    async def counted_group_add(group, channel):
        joins.append(time.monotonic())
        await group_add(group, channel)

    monkeypatch.setattr(layer, "group_add", counted_group_add)
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    # Past the first join's "day", and joined again since: the case under test.
    first = joins[0]
    deadline = time.monotonic() + 30
    while not (time.monotonic() > first + 1.5 and joins[-1] > first + 1.0):
        assert time.monotonic() < deadline, "the feed never joined its group again"
        await asyncio.sleep(0.05)
    await layer.group_send(farm_group(world.farm_a.id), vehicle_message(world.robot.id, 61.5))
    assert [m["lat"] for m in await messages_of_next_frame(socket)] == [61.5]


@pytest.mark.parametrize(
    "path",
    [
        "/ws/farms/farm-a/live/../live/",
        "/ws/farms/farm-a/live",
        "/ws/farms/farm a/live/",
        "/ws/nowhere/",
        "/ws/farms/%00/live/",
    ],
)
async def test_a_path_that_matches_no_socket_is_refused_at_the_handshake(world, cookies, path):
    communicator = WebsocketCommunicator(application, path, headers=[ORIGIN, cookies["owner"]])
    connected, code = await communicator.connect()
    await communicator.disconnect(timeout=5)
    assert not connected and code == 4404


@pytest.mark.parametrize(
    "frame",
    [{"text_data": "not json"}, {"text_data": "{"}, {"bytes_data": b"\x00\x01"}],
    ids=["text", "half-json", "binary"],
)
async def test_a_frame_that_is_not_json_is_answered_with_an_error_and_the_map_stays_live(
    world, cookies, sockets, frame
):
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    await socket.send_to(**frame)
    error = await socket.receive_json_from(timeout=10)
    assert error["type"] == "error" and "JSON" in error["error"]
    await socket.send_json_to({"type": "ping"})
    assert (await socket.receive_json_from(timeout=10))["type"] == "pong"


async def test_an_oversized_frame_closes_the_socket_with_a_4xxx_code(world, cookies, sockets):
    socket, _ = await connected_with_snapshot(sockets, "farm-a", cookies["owner"])
    await socket.send_to(text_data='{"type": "ping", "pad": "' + "x" * 70_000 + '"}')
    closed = await socket.receive_output(timeout=5)
    assert closed == {"type": "websocket.close", "code": 4413}


def test_a_live_map_has_no_channel_of_its_own_the_farm_feed_listens(settings):
    # With a channel per browser, Redis would run a receive loop for each that is
    # never sent anything; the consumer asks for no channel layer, by name.
    assert LiveConsumer.channel_layer_alias == NO_CHANNEL_LAYER
    assert NO_CHANNEL_LAYER not in settings.CHANNEL_LAYERS
    assert get_channel_layer(NO_CHANNEL_LAYER) is None
