"""The manned tractor's scripted driver and its pose stream."""

from agents import demo_farm
from agents.behaviours.tractor import DRIVING, IDLE, TractorBehaviour
from agents.cli import TRACTOR_LIMITS
from agents.clock import ManualClock
from agents.hardware.sim import SimVehicle
from agents.m2m import M2MSocket
from tests.agents.helpers import answer
from tests.waiting import wait_until


def make(clock: ManualClock):
    lat, lon = demo_farm.latlon(20.0, 40.0)
    vehicle = SimVehicle("Arvaker", lat, lon, 90.0, limits=TRACTOR_LIMITS, seed=1)
    sock = M2MSocket("Arvaker")
    return vehicle, sock, TractorBehaviour("Arvaker", vehicle, vehicle.frame, sock, clock.now)


def run(vehicle, tractor, clock, seconds: float, dt: float = 0.1, each=None) -> None:
    for _ in range(round(seconds / dt)):
        vehicle.step(dt)
        clock.advance(dt)
        tractor.tick(dt, 0.0)
        if each:
            each()


def test_the_driver_works_the_rows_at_about_6_kmh_and_faster_in_the_turns():
    clock = ManualClock()
    vehicle, sock, tractor = make(clock)
    row_speeds, turn_speeds = [], []

    def watch() -> None:
        if tractor.pursuit is None or tractor.pursuit.progress < 0.02:
            return  # still on the road to the field
        turning = abs(vehicle.drive.yaw_rate_rps) > 0.2
        (turn_speeds if turning else row_speeds).append(vehicle.speed_mps)

    try:
        run(vehicle, tractor, clock, 400.0, each=watch)
        assert tractor.state == DRIVING
        rows = sorted(row_speeds)[len(row_speeds) // 2]
        turns = sorted(turn_speeds)[len(turn_speeds) // 2]
        assert 1.5 < rows < 1.85  # about 6 km/h
        assert turns > rows
    finally:
        sock.close()


def arrived(sock: M2MSocket, at_least: int = 1, timeout_s: float = 5.0) -> list:
    """Datagrams waiting on `sock`, once at least `at_least` of them have come."""
    got: list = []

    def enough() -> bool:
        got.extend(sock.poll())
        return len(got) >= at_least

    wait_until(enough, timeout_s, f"{at_least} datagrams", every_s=0.005)
    return got + sock.poll()


def test_it_streams_its_pose_to_a_subscriber_and_says_when_it_is_in_the_field():
    clock = ManualClock()
    vehicle, sock, tractor = make(clock)
    follower = M2MSocket("Alsvinn")
    try:
        follower.send(sock.address, "subscribe")
        for message in arrived(sock):
            tractor.on_message(message)
        run(vehicle, tractor, clock, 60.0)
        poses = [m for m in arrived(follower, at_least=45) if m.type == "pose"]
        assert 45 <= len(poses) <= 51  # 10 Hz for the 5 s a subscription lasts
        assert tractor.sample()["extras"]["followers"] == 0  # it went quiet: dropped
        follower.send(sock.address, "subscribe")
        for message in arrived(sock):
            tractor.on_message(message)
        run(vehicle, tractor, clock, 200.0)
        assert any(m.body["in_field"] for m in arrived(follower) if m.type == "pose")
    finally:
        sock.close()
        follower.close()


def test_stop_all_halts_the_simulated_driver_until_lifted():
    clock = ManualClock()
    vehicle, sock, tractor = make(clock)
    try:
        run(vehicle, tractor, clock, 20.0)
        tractor.on_answer(answer(stop=True))
        run(vehicle, tractor, clock, 10.0)
        assert tractor.state == IDLE and vehicle.speed_mps < 0.01
        tractor.on_answer(answer(stop=False))
        run(vehicle, tractor, clock, 5.0)
        assert tractor.state == DRIVING and vehicle.speed_mps > 0.5
    finally:
        sock.close()


def test_the_driver_lowers_the_implement_on_the_rows_and_lifts_it_on_the_road_and_in_turns():
    clock = ManualClock()
    vehicle, sock, tractor = make(clock)
    road, rows, turns = [], [], []

    def watch() -> None:
        working = tractor.sample()["extras"]["working"]
        if tractor.pursuit is None or tractor.pursuit.progress < 0.02:
            road.append(working)
        elif abs(vehicle.drive.yaw_rate_rps) > 0.2:
            turns.append(working)
        else:
            rows.append(working)

    try:
        run(vehicle, tractor, clock, 400.0, each=watch)
        assert road and not any(road)
        assert sum(rows) > 0.9 * len(rows)
        assert turns and sum(turns) < 0.1 * len(turns)
    finally:
        sock.close()
