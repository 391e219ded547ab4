"""A follower agent process halts when its leader's stream stops and resumes by itself;
it uses the poses' own times: a leader whose clock is off is measured, a stale stream
is not followed.

The leader here is the test: a real UDP socket that answers subscriptions with
10 Hz poses of a tractor driving east, exactly as a tractor agent does (echoing
each subscribe for the clock offset), so the test knows to the millisecond when
the last pose left.
"""

import threading
import time

import httpx
import pytest

from agents import demo_farm
from agents.m2m import M2MSocket
from agents.protocol import iso_utc
from tests.integration.conftest import start_robot, wait_until
from tests.integration.test_agent_waypoints import unix

pytestmark = pytest.mark.integration

LEADER_SPEED_MPS = 1.5


class FakeLeader:
    def __init__(self, clock_offset_s: float = 0.0, echo: bool = True) -> None:
        # A leader whose clock is `clock_offset_s` off; `echo` False: an older leader
        # that sends no clock exchange.
        self.sock = M2MSocket("Arvaker", wall=lambda: time.time() + clock_offset_s)
        self.echo = echo
        self.sync: dict = {}
        self.east_m = 30.0
        self.streaming = threading.Event()
        self.streaming.set()
        self.stopped = threading.Event()
        self.subscribers: set = set()
        self.last_pose_at = 0.0
        self.sending = threading.Lock()  # held while a pose goes out
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stopped.is_set():
            for message in self.sock.poll():
                if message.type == "subscribe":
                    self.subscribers.add(message.addr)
                    self.sync[message.addr] = [message.t, round(message.received_at, 3)]
            with self.sending:
                self._stream()
            time.sleep(0.1)  # the leader's own 10 Hz beat, not a wait in the test

    def _stream(self) -> None:
        if self.streaming.is_set():
            self.east_m += LEADER_SPEED_MPS * 0.1
            lat, lon = demo_farm.latlon(self.east_m, 15.0)
            for addr in self.subscribers:
                echo = {"sync": self.sync[addr]} if self.echo else {}
                self.sock.send(
                    addr,
                    "pose",
                    lat=lat,
                    lon=lon,
                    heading=90.0,
                    speed=LEADER_SPEED_MPS,
                    yaw_rate=0.0,
                    in_field=False,
                    **echo,
                )
            self.last_pose_at = time.time()

    def pause(self) -> float:
        """Stop streaming; the time of the last pose sent (none is half-way out)."""
        with self.sending:
            self.streaming.clear()
            return self.last_pose_at

    def close(self) -> None:
        self.stopped.set()
        self.thread.join(timeout=2)
        self.sock.close()


def announce(server, leader: FakeLeader) -> None:
    """Report as the manned tractor, so the server knows where its m2m endpoint is."""
    lat, lon = demo_farm.latlon(leader.east_m, 15.0)
    body = {
        "boot_id": "test-leader-boot",
        "task_status": [],
        "m2m": leader.sock.endpoint,
        "samples": [
            {
                "seq": 0,
                "t": iso_utc(time.time()),
                "lat": lat,
                "lon": lon,
                "heading": 90.0,
                "speed": 0.0,
                "battery": 80.0,
                "state": "driving",
            }
        ],
    }
    answer = httpx.post(
        server.url + "/api/agent/v1/report",
        json=body,
        timeout=5,
        headers={"Authorization": f"Bearer {server.keys['Arvaker']}"},
    )
    assert answer.status_code == 200, answer.text


def robot_samples(server) -> list[tuple]:
    """The robot's stored samples: (unix time, speed, state, waiting for its leader, u_cmd)."""
    rows = server.query(
        "SELECT t, speed, state, json_extract(extras, '$.waiting_for_leader'), "
        "json_extract(extras, '$.u_cmd') "
        "FROM vehicles_telemetrysample WHERE vehicle_id = ? ORDER BY seq",
        server.vehicle_id("Alsvinn"),
    )
    return [(unix(t), speed, state, bool(waiting), u) for t, speed, state, waiting, u in rows]


def following_at_speed(server, settled_s: float = 2.0) -> bool:
    """The robot's last stored `settled_s`: following, well over 0.5 m/s throughout
    (a robot still catching up overshoots and may slow again)."""
    samples = robot_samples(server)
    if not samples or samples[-1][0] - samples[0][0] < settled_s:
        return False
    recent = [s for s in samples if s[0] > samples[-1][0] - settled_s]
    return all(s[1] > 0.8 and not s[3] for s in recent)


def halted_after(server, since: float) -> bool:
    """Waiting for its leader and standing (under 0.1 m/s), after `since`."""
    return any(s[0] > since and s[3] and s[1] < 0.1 for s in robot_samples(server))


def moving_after(server, since: float) -> bool:
    return any(s[0] > since and not s[3] and s[1] > 0.5 for s in robot_samples(server))


def test_a_follower_halts_within_1_2_s_of_a_silent_leader_and_resumes(
    fleet_server, agents, tmp_path
):
    leader = FakeLeader()
    leader.thread.start()
    try:
        announce(fleet_server, leader)
        robot = start_robot(fleet_server, agents, tmp_path, speedup=1.0)
        wait_until(lambda: robot.stats().get("posts_ok"), 15, "the robot's first report")
        farmer = fleet_server.farmer()
        farmer.command(
            fleet_server.vehicle_id("Alsvinn"),
            "follow_leader",
            leader_id=fleet_server.vehicle_id("Arvaker"),
            mode="back",
            lambda_m=5.0,
        )
        wait_until(lambda: leader.subscribers, 10, "the follower's subscription")
        wait_until(lambda: following_at_speed(fleet_server), 30, "the robot following at speed")
        last_pose_at = leader.pause()
        wait_until(
            lambda: halted_after(fleet_server, last_pose_at), 20, "the robot braked to a halt"
        )
        resumed_at = time.time()
        leader.streaming.set()
        wait_until(lambda: moving_after(fleet_server, resumed_at), 20, "the robot following again")
        robot.stop()
    finally:
        leader.close()

    samples = robot_samples(fleet_server)
    before = [s for s in samples if last_pose_at - 1.0 < s[0] <= last_pose_at]
    assert before and all(not s[3] for s in before) and min(s[1] for s in before) > 0.5
    halted = next(s for s in samples if s[0] > last_pose_at and s[3])
    halt_latency_s = halted[0] - last_pose_at
    assert 0.9 <= halt_latency_s <= 1.2, halt_latency_s
    gap = [s for s in samples if last_pose_at < s[0] < resumed_at]
    assert all(s[2] == "following_leader" for s in gap)  # it waits; it does not give up
    assert all(s[4] == 0.0 for s in gap if s[0] >= halted[0])  # commanded to a halt
    assert gap[-1][1] < 0.1  # and braked to a standstill within the 0.8 m/s² limit
    back = next(s for s in samples if s[0] > resumed_at and not s[3])
    assert back[0] - resumed_at < 0.6
    assert max(s[1] for s in samples if s[0] > resumed_at) > 0.5
    print(f"halt latency {halt_latency_s:.3f} s; resumed after {back[0] - resumed_at:.3f} s")


def follow(fleet_server, agents, tmp_path, leader: FakeLeader):
    announce(fleet_server, leader)
    robot = start_robot(fleet_server, agents, tmp_path, speedup=1.0)
    wait_until(lambda: robot.stats().get("posts_ok"), 15, "the robot's first report")
    fleet_server.farmer().command(
        fleet_server.vehicle_id("Alsvinn"),
        "follow_leader",
        leader_id=fleet_server.vehicle_id("Arvaker"),
        mode="back",
        lambda_m=5.0,
    )
    wait_until(lambda: leader.subscribers, 10, "the follower's subscription")
    return robot


def robot_speeds(fleet_server) -> list[float]:
    rows = fleet_server.query(
        "SELECT speed FROM vehicles_telemetrysample WHERE vehicle_id = ? ORDER BY seq",
        fleet_server.vehicle_id("Alsvinn"),
    )
    return [float(speed or 0.0) for (speed,) in rows]


def test_a_leader_whose_clock_runs_2_s_ahead_is_measured_and_followed(
    fleet_server, agents, tmp_path
):
    leader = FakeLeader(clock_offset_s=2.0)
    leader.thread.start()
    try:
        robot = follow(fleet_server, agents, tmp_path, leader)
        wait_until(lambda: max(robot_speeds(fleet_server), default=0) > 1.0, 30, "the robot moving")
        dropped = robot.stats().get("m2m_dropped", {})
        assert dropped.get("future", 0) <= 2, dropped  # at most the first, before any echo
    finally:
        leader.close()


def test_a_stream_stamped_3_s_in_the_past_is_not_followed_and_is_counted_as_stale(
    fleet_server, agents, tmp_path
):
    leader = FakeLeader(clock_offset_s=-3.0, echo=False)  # no exchange to measure it by
    leader.thread.start()
    try:
        robot = follow(fleet_server, agents, tmp_path, leader)
        wait_until(
            lambda: robot.stats().get("m2m_dropped", {}).get("stale", 0) >= 50,
            30,
            "fifty stale poses dropped",
        )
        waiting = fleet_server.query(
            "SELECT json_extract(extras, '$.waiting_for_leader') FROM vehicles_telemetrysample "
            "WHERE vehicle_id = ? AND state = 'following_leader' ORDER BY seq",
            fleet_server.vehicle_id("Alsvinn"),
        )
        assert waiting and all(flag for (flag,) in waiting)
        assert max(robot_speeds(fleet_server)) < 0.05
    finally:
        leader.close()
