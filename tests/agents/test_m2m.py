"""Vehicle to vehicle over real UDP sockets on 127.0.0.1."""

import json
import random
import socket
import time

import pytest

from agents.clock import ManualClock
from agents.m2m import ChargingClient, LeaderLink, M2MSocket, PoseStreamer, decode

POSE = {
    "lat": 60.87,
    "lon": 10.61,
    "heading": 90.0,
    "speed": 1.6,
    "yaw_rate": 0.0,
    "in_field": True,
}


def receive(sock: M2MSocket, count: int = 1, timeout_s: float = 2.0) -> list:
    got: list = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        got.extend(sock.poll())
        time.sleep(0.005)
    return got


@pytest.fixture
def pair():
    a, b = M2MSocket("Arvaker"), M2MSocket("Alsvinn")
    yield a, b
    a.close()
    b.close()


def test_a_datagram_carries_version_type_sender_seq_and_time(pair):
    a, b = pair
    a.send(b.address, "pose", **POSE)
    a.send(b.address, "pose", **POSE)
    first, second = receive(b, 2)
    assert (first.type, first.sender, first.body["v"]) == ("pose", "Arvaker", 1)
    assert second.seq == first.seq + 1 and abs(first.t - time.time()) < 5


@pytest.mark.parametrize(
    "data, reason",
    [
        (b"\x00\xff garbage", "malformed"),
        (b"[1, 2, 3]", "malformed"),
        (json.dumps({"v": 2, "type": "pose"}).encode(), "version"),
        (
            json.dumps(
                {"v": 1, "type": "launch_missiles", "from": "x", "seq": 1, "t": 1.0}
            ).encode(),
            "type",
        ),
        (
            json.dumps({"v": 1, "type": "pose", "from": "x", "seq": 1, "t": 1.0}).encode(),
            "malformed",
        ),
        (
            json.dumps(
                {"v": 1, "type": "pose", "from": "x", "seq": "1", "t": 1.0, **POSE}
            ).encode(),
            "malformed",
        ),
        (
            json.dumps(
                {"v": 1, "type": "pose", "from": "x", "seq": 1, "t": 1.0, **{**POSE, "lat": True}}
            ).encode(),
            "malformed",
        ),
        (b'{"v": 1, "type": "pose", "from": "x", "seq": 1, "t": NaN}', "malformed"),
    ],
)
def test_malformed_and_foreign_datagrams_are_dropped_by_reason(data, reason):
    message, why = decode(data, ("127.0.0.1", 1))
    assert message is None and why == reason


def test_garbage_on_the_wire_is_counted_and_the_socket_keeps_working(pair):
    a, b = pair
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for junk in (b"", b"\xff" * 3000, b"{", b'{"v": 1}', b"null"):
        raw.sendto(junk, b.address)
    raw.close()
    a.send(b.address, "subscribe")
    got = receive(b, 1)
    assert [m.type for m in got] == ["subscribe"]
    assert b.dropped_total == 5


def test_the_leader_streams_at_10_hz_to_subscribers_heard_in_the_last_3_s(pair):
    leader_sock, follower_sock = pair
    clock = ManualClock()
    streamer = PoseStreamer(leader_sock)
    follower = LeaderLink(follower_sock, leader_sock.address)
    follower.tick(clock.now())
    for message in receive(leader_sock, 1):
        streamer.handle(message, clock.now())
    assert follower_sock.address in streamer.subscribers
    rng = random.Random(5)
    for k in range(40):  # 2 s of 50 ms steps, each woken a little late -> 20 poses at 10 Hz
        clock.advance(k * 0.05 + rng.uniform(0.0, 0.002) - clock.now())
        streamer.tick(clock.now(), POSE, step_s=0.05)
    sent = len(receive(follower_sock, 20))
    assert sent == 20
    clock.advance(3.1)  # the follower went quiet
    streamer.tick(clock.now(), POSE)
    assert streamer.subscribers == {}


def test_a_follower_sees_a_stream_older_than_the_timeout_as_no_leader(pair):
    leader_sock, follower_sock = pair
    clock = ManualClock()
    follower = LeaderLink(follower_sock, leader_sock.address, timeout_s=1.0)
    assert follower.fresh(clock.now()) is None
    leader_sock.send(follower_sock.address, "pose", **POSE)
    for message in receive(follower_sock):
        assert follower.handle(message, clock.now())
    assert follower.fresh(clock.now()).speed_mps == 1.6
    clock.advance(1.01)
    assert follower.fresh(clock.now()) is None


def test_a_follower_ignores_poses_from_anyone_but_its_leader(pair):
    leader_sock, follower_sock = pair
    stranger = M2MSocket("Stranger")
    follower = LeaderLink(follower_sock, leader_sock.address)
    stranger.send(follower_sock.address, "pose", **POSE)
    for message in receive(follower_sock):
        assert not follower.handle(message, 0.0)
    assert follower.latest is None
    stranger.close()


def test_a_reordered_older_pose_does_not_replace_a_newer_one(pair):
    leader_sock, follower_sock = pair
    follower = LeaderLink(follower_sock, leader_sock.address)
    leader_sock.send(follower_sock.address, "pose", **POSE)
    leader_sock.send(follower_sock.address, "pose", **{**POSE, "speed": 0.5})
    first, second = receive(follower_sock, 2)
    follower.handle(second, 0.0)
    follower.handle(first, 0.1)
    assert follower.latest.speed_mps == 0.5


def test_a_charging_request_is_retried_until_answered(pair):
    robot_sock, station_sock = pair
    clock = ManualClock()
    client = ChargingClient(robot_sock, station_sock.address, timeout_s=10.0)
    request_id = client.request("plug_request", clock.now(), lat=60.0, lon=10.0)
    for _ in range(4):
        clock.advance(0.5)
        assert client.tick(clock.now()) is None
    requests = receive(station_sock, 5)
    assert len(requests) == 5 and {m.body["request_id"] for m in requests} == {request_id}
    station_sock.send(robot_sock.address, "plugged", request_id=request_id)
    answers = [client.handle(m, clock.now()) for m in receive(robot_sock)]
    assert answers == ["plugged"] and client.pending is None


def test_a_busy_answer_keeps_the_request_open_and_renews_its_deadline(pair):
    robot_sock, station_sock = pair
    clock = ManualClock()
    client = ChargingClient(robot_sock, station_sock.address, timeout_s=2.0)
    request_id = client.request("plug_request", clock.now())
    clock.advance(1.5)
    station_sock.send(robot_sock.address, "busy", request_id=request_id, queue_position=2)
    assert [client.handle(m, clock.now()) for m in receive(robot_sock)] == ["busy"]
    clock.advance(1.5)
    assert client.tick(clock.now()) is None and client.queue_position == 2


def test_an_unanswered_request_times_out_once(pair):
    robot_sock, station_sock = pair
    clock = ManualClock()
    client = ChargingClient(robot_sock, station_sock.address, timeout_s=1.0)
    client.request("unplug_request", clock.now())
    clock.advance(1.0)
    assert client.tick(clock.now()) == "timeout"
    assert client.tick(clock.now()) is None


def test_an_answer_to_an_older_request_is_ignored(pair):
    robot_sock, station_sock = pair
    client = ChargingClient(robot_sock, station_sock.address)
    client.request("plug_request", 0.0)
    station_sock.send(robot_sock.address, "plugged", request_id="not-this-one")
    assert [client.handle(m, 0.1) for m in receive(robot_sock)] == [None]
    assert client.pending is not None


# --- time: the pose's own clock, the offset, stale and future poses ----------------------


class SkewedClock:
    """A wall clock `offset_s` off the real one (a vehicle whose clock is wrong), or off
    a still one (`base`), so an exchange takes no time however busy the machine is."""

    def __init__(self, offset_s: float, base: float | None = None) -> None:
        self.offset_s = offset_s
        self.base = base

    def __call__(self) -> float:
        return (time.time() if self.base is None else self.base) + self.offset_s


def subscribe_and_stream(leader_sock, follower_sock, link, now: float, poses: int = 1) -> None:
    """One exchange: the follower subscribes, the leader answers with poses."""
    streamer = PoseStreamer(leader_sock)
    link.tick(now)
    for message in receive(leader_sock, 1):
        streamer.handle(message, now)
    for k in range(poses):
        streamer._last_sent = -1e9  # due now
        streamer.tick(now + 0.1 * k, POSE)
    for message in receive(follower_sock, poses):
        link.handle(message, now)


def test_each_pose_echoes_the_followers_subscribe(pair):
    leader_sock, follower_sock = pair
    link = LeaderLink(follower_sock, leader_sock.address)
    subscribe_and_stream(leader_sock, follower_sock, link, 0.0)
    assert link.latest is not None
    sync = link.clock.offset_s
    # Both sockets read this machine's clock: the estimate is off by at most half the
    # difference of the two legs' delays, which a busy machine can make tens of ms.
    assert sync is not None and abs(sync) < 0.5


def test_a_leader_whose_clock_is_2_s_ahead_is_measured_and_its_pose_is_fresh():
    # Both clocks stand still: on a busy machine one leg of a real exchange can take a
    # few hundred ms longer than the other, and the estimate is off by half of that.
    still = time.time()
    leader_sock = M2MSocket("Arvaker", wall=SkewedClock(2.0, base=still))
    follower_sock = M2MSocket("Alsvinn", wall=SkewedClock(0.0, base=still))
    try:
        link = LeaderLink(follower_sock, leader_sock.address)
        subscribe_and_stream(leader_sock, follower_sock, link, 10.0)
        assert link.clock.offset_s == pytest.approx(2.0, abs=2e-3)  # the wire carries ms
        assert link.latest is not None and link.age_s(10.0) < 0.1
        assert link.fresh(10.0) is not None and follower_sock.dropped_total == 0
    finally:
        leader_sock.close()
        follower_sock.close()


def test_a_pose_stamped_in_the_future_or_older_than_the_timeout_is_dropped_by_reason(pair):
    leader_sock, follower_sock = pair
    link = LeaderLink(follower_sock, leader_sock.address, timeout_s=1.0)
    subscribe_and_stream(leader_sock, follower_sock, link, 0.0)  # the offset: about 0
    first = link.latest
    for seq, (t, reason) in enumerate(
        ((time.time() + 5.0, "future"), (time.time() - 3.0, "stale"))
    ):
        body = {"v": 1, "type": "pose", "from": "Arvaker", "seq": 900 + seq, "t": t, **POSE}
        # Sent from the leader's own address, as a leader with a confused clock would.
        leader_sock._sock.sendto(json.dumps(body).encode(), follower_sock.address)
        for message in receive(follower_sock):
            link.handle(message, 0.5)
        assert follower_sock.dropped[reason] == 1
        assert link.latest is first  # never used
    assert link.fresh(0.5) is first


def test_a_stream_without_any_echo_takes_the_clocks_to_agree(pair):
    leader_sock, follower_sock = pair
    link = LeaderLink(follower_sock, leader_sock.address)
    leader_sock.send(follower_sock.address, "pose", **POSE)  # an older leader: no sync
    for message in receive(follower_sock):
        link.handle(message, 3.0)
    assert link.clock.offset_s is None and link.age_s(3.0) < 0.1


def test_after_the_leaders_clock_jumps_no_pose_is_used_until_the_offset_is_measured_again():
    skew = SkewedClock(0.0)
    leader_sock, follower_sock = M2MSocket("Arvaker", wall=skew), M2MSocket("Alsvinn")
    try:
        link = LeaderLink(follower_sock, leader_sock.address)
        clock = ManualClock()
        subscribe_and_stream(leader_sock, follower_sock, link, clock.now())
        assert link.fresh(clock.now()) is not None
        skew.offset_s = 30.0  # NTP stepped the leader's clock
        used = []
        for _ in range(3):  # three exchanges agree on the new offset
            clock.advance(0.5)
            before = link.latest
            subscribe_and_stream(leader_sock, follower_sock, link, clock.now())
            used.append(link.latest is not before)
        # The third agreeing exchange settles it, and its own pose is used.
        assert used == [False, False, True] and follower_sock.dropped["clock"] == 2
        assert link.clock.jumps == 1
        assert link.clock.offset_s == pytest.approx(30.0, abs=0.05)
        clock.advance(0.5)
        subscribe_and_stream(leader_sock, follower_sock, link, clock.now())
        assert link.fresh(clock.now()) is not None and link.age_s(clock.now()) < 0.1
    finally:
        leader_sock.close()
        follower_sock.close()


def test_a_pose_with_a_broken_echo_is_malformed():
    body = {"v": 1, "type": "pose", "from": "x", "seq": 1, "t": 1.0, **POSE, "sync": ["a", 1]}
    message, why = decode(json.dumps(body).encode(), ("127.0.0.1", 1))
    assert message is None and why == "malformed"
