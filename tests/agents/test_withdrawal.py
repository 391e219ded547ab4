"""A directive the server withdraws halts the vehicle: the robot and the station.

The server withdraws a directive by no longer carrying it in its answers (the
farmer cancelled it, a newer command replaced it, it expired). Each case below
is one the issue names: withdrawn, replaced, expired, repeated, a lower
revision, and a withdrawal while charging, while holding for a lost lease and
during a Stop.
"""

import time

import pytest

from agents.behaviours.robot import (
    CHARGING,
    FOLLOWING_LEADER,
    FOLLOWING_WAYPOINTS,
    GOING_TO_CHARGING_STATION,
    HOLDING,
    IDLE,
    STOPPED,
)
from agents.hardware.sim import BatteryModel
from agents.m2m import M2MSocket
from tests.agents.helpers import StatusRecorder, answer, directive, send_pose
from tests.agents.test_robot import Rig, waypoints_task


@pytest.fixture
def rig():
    rig = Rig()
    yield rig
    rig.close()


def under_way(rig: Rig, task: dict, seconds: float = 8.0) -> None:
    rig.robot.on_answer(answer(task))
    rig.run(seconds)
    assert rig.robot.state == FOLLOWING_WAYPOINTS and rig.vehicle.speed_mps > 0.5


def halts(rig: Rig) -> None:
    """The wheels are told to stop at once and the robot stands within a few seconds."""
    assert rig.robot.u_cmd == 0.0
    rig.run(4.0)
    assert rig.vehicle.speed_mps < 0.01
    rig.run(10.0)
    assert rig.vehicle.speed_mps < 0.01 and rig.robot.state == IDLE


def test_a_withdrawn_task_halts_goes_idle_and_says_where_it_stopped(rig):
    under_way(rig, waypoints_task(rig))
    rig.robot.on_answer(answer(None))
    assert rig.robot.state == IDLE and rig.robot.task is None
    last = rig.status.last(1)
    assert last["status"] == "failed" and last["message"].startswith("halted at ")
    assert 0.0 < last["progress"] < 1.0
    halts(rig)


def test_a_replaced_task_hands_over_and_the_old_one_says_it_halted(rig):
    under_way(rig, waypoints_task(rig))
    rig.robot.on_answer(answer(waypoints_task(rig, task_id=2, revision=2)))
    assert rig.status.last(1)["status"] == "failed"
    assert "replaced" in rig.status.last(1)["message"]
    assert rig.robot.task.key == (2, 2) and rig.status.last(2)["status"] == "running"


def test_a_replacement_that_already_expired_halts_and_never_starts(rig):
    under_way(rig, waypoints_task(rig))
    stale = directive(2, "follow_waypoints", {"waypoints": rig.route((0, 20))}, 2, -5.0)
    rig.robot.on_answer(answer(stale))
    assert rig.robot.state == IDLE and rig.status.statuses(2) == []
    halts(rig)


def test_a_repeated_pair_carries_on_and_after_the_end_never_starts_again(rig):
    task = waypoints_task(rig)
    under_way(rig, task)
    rig.robot.on_answer(answer(task))
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    rig.run(90.0, until=lambda: rig.robot.state == IDLE)
    assert rig.status.last(1)["status"] == "succeeded"
    rig.robot.on_answer(answer(task))  # the server has not read "succeeded" yet
    rig.run(1.0)
    assert rig.robot.state == IDLE and rig.status.last(1)["status"] == "succeeded"


def test_an_answer_with_a_lower_revision_does_not_carry_the_task_in_hand(rig):
    under_way(rig, waypoints_task(rig, task_id=1, revision=5))
    rig.robot.on_answer(answer(waypoints_task(rig, task_id=1, revision=4)))
    assert rig.robot.state == IDLE and rig.status.statuses(1)[-1] == "failed"
    halts(rig)


def test_a_task_withdrawn_while_holding_for_the_lease_is_not_resumed(rig):
    under_way(rig, waypoints_task(rig))
    rig.link_age_s = 11.0
    rig.run(3.0)
    assert rig.robot.state == HOLDING
    rig.link_age_s = 0.0  # the server is back, and the farmer cancelled meanwhile
    rig.robot.on_answer(answer(None))
    assert rig.robot.state == IDLE
    halts(rig)


def test_a_task_withdrawn_during_a_stop_is_dropped_when_the_stop_is_released(rig):
    under_way(rig, waypoints_task(rig))
    rig.robot.on_answer(answer(None, stop=True))
    assert rig.robot.state == STOPPED
    assert rig.status.last(1)["status"] == "running"  # a Stop is not a withdrawal
    rig.robot.on_answer(answer(None, stop=False))  # released with no task
    assert rig.robot.state == IDLE and rig.robot.task is None
    assert rig.status.last(1)["status"] == "failed"
    halts(rig)


def test_a_released_robot_on_a_low_battery_stays_where_it_is():
    rig = Rig(battery=BatteryModel(level=20.0), station=True)
    try:
        rig.robot.on_answer(answer(None, stop=True))
        rig.robot.on_answer(answer(None, stop=False))
        rig.run(5.0)
        assert rig.robot.state == IDLE and rig.vehicle.speed_mps < 0.01
        assert "battery low" in rig.robot.sample()["extras"]["waiting"]
    finally:
        rig.close()


def test_released_on_its_own_way_to_charge_it_stays_where_it_is():
    rig = Rig(battery=BatteryModel(level=20.0), station=True)
    try:
        rig.robot.on_answer(answer(None))
        rig.run(3.0)
        assert rig.robot.state == GOING_TO_CHARGING_STATION
        rig.robot.on_answer(answer(None, stop=True))
        rig.robot.on_answer(answer(None, stop=False))
        assert rig.robot.state == IDLE and rig.robot.visit is None
        halts(rig)
    finally:
        rig.close()


def test_a_task_withdrawn_on_the_way_to_charge_halts_there_and_then():
    battery = BatteryModel(level=25.5, drain_pct_per_m=0.05, charge_pct_per_s=2.0)
    rig = Rig(battery=battery, station=True)
    try:
        route = rig.route((10, 0), (60, 0), (60, 10))
        rig.robot.on_answer(answer(directive(8, "follow_waypoints", {"waypoints": route})))
        rig.run(60.0, until=lambda: rig.robot.state == GOING_TO_CHARGING_STATION)
        rig.run(1.0)
        rig.robot.on_answer(answer(None))
        assert rig.robot.state == IDLE and rig.status.last(8)["status"] == "failed"
        halts(rig)
    finally:
        rig.close()


def test_a_task_withdrawn_while_charging_is_not_resumed_after_the_charge():
    battery = BatteryModel(level=25.5, drain_pct_per_m=0.05, charge_pct_per_s=2.0)
    rig = Rig(battery=battery, station=True)
    try:
        route = rig.route((10, 0), (60, 0), (60, 10))
        rig.robot.on_answer(answer(directive(8, "follow_waypoints", {"waypoints": route})))
        rig.run(120.0, until=lambda: rig.vehicle.battery.plugged)
        assert rig.robot.state == CHARGING
        rig.robot.on_answer(answer(None))
        assert rig.robot.state == CHARGING and rig.vehicle.battery.plugged  # the charge goes on
        assert rig.status.last(8)["status"] == "failed"
        rig.run(120.0, until=lambda: rig.robot.state != CHARGING)
        assert rig.robot.state == IDLE and rig.vehicle.battery.level_pct() >= 89.0
        halts(rig)
    finally:
        rig.close()


def test_a_withdrawn_trip_to_the_charging_station_ends_the_charge():
    rig = Rig(battery=BatteryModel(level=60.0, charge_pct_per_s=0.5), station=True)
    try:
        station = rig.robot.station
        params = {
            "station_name": "ACS",
            "station_lat": station.lat,
            "station_lon": station.lon,
            "station_m2m": {"host": station.address[0], "port": station.address[1]},
            "waypoints": [],
        }
        rig.robot.on_answer(answer(directive(9, "go_to_charging_station", params)))
        rig.run(60.0, until=lambda: rig.vehicle.battery.plugged)
        rig.robot.on_answer(answer(None))
        assert not rig.vehicle.battery.plugged  # the charger stops as soon as it asks
        rig.run(30.0, until=lambda: rig.robot.state == IDLE)
        assert rig.robot.state == IDLE and rig.charger.state in ("returning_cable", "at_wall")
        assert rig.status.last(9)["status"] == "failed"
    finally:
        rig.close()


def test_a_follow_leader_task_says_how_it_is_going_instead_of_a_percentage(rig):
    leader = M2MSocket("Arvaker")
    try:
        params = {
            "leader_m2m": leader.endpoint,
            "mode": "back",
            "lambda_m": 5.0,
            "controller": "default",
        }
        rig.robot.on_answer(answer(directive(5, "follow_leader", params)))
        assert rig.robot.state == FOLLOWING_LEADER
        lead_east, speed = 25.0, 1.0

        def stream(seconds: float) -> None:
            nonlocal lead_east
            for _ in range(round(seconds / 0.1)):
                lead_east += speed * 0.1
                lat, lon = rig.latlon(lead_east, 0.0)
                send_pose(leader, rig.sock.address, lat, lon, 90.0, speed)
                time.sleep(0.001)
                rig.run(0.1)

        rig.run(0.5)
        assert rig.status.last(5)["message"] == "waiting for the leader's position"
        stream(2.0)
        assert rig.status.last(5)["message"].startswith("joining (")
        assert "m to go)" in rig.status.last(5)["message"]
        stream(60.0)
        assert rig.status.last(5)["message"] == "in the slot"
        speed = 0.0
        stream(3.0)
        assert rig.status.last(5)["message"] == "waiting: leader stopped"
        assert rig.robot.sample()["extras"]["waiting"] == "waiting: leader stopped"
        rig.run(1.5)  # no fresh pose for longer than the link timeout
        assert rig.status.last(5)["message"] == "waiting: leader link lost"
    finally:
        leader.close()


# --- the charging station -------------------------------------------------------------


class Station:
    def __init__(self) -> None:
        from agents.behaviours.charger import ChargerBehaviour
        from agents.clock import ManualClock

        self.clock = ManualClock()
        self.sock = M2MSocket("ACS")
        self.robot = M2MSocket("Alsvinn")
        self.status = StatusRecorder()
        self.charger = ChargerBehaviour("ACS", self.sock, self.status, self.clock.now)

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / 0.05)):
            self.clock.advance(0.05)
            self.charger.tick(0.05, 0.0)

    def plug(self, task_id: int = 20) -> dict:
        params = {"robot_name": "Alsvinn", "robot_m2m": self.robot.endpoint}
        task = directive(task_id, "plug_cable", params, revision=task_id)
        self.charger.on_answer(answer(task))
        return task

    def close(self) -> None:
        self.sock.close()
        self.robot.close()


@pytest.fixture
def station():
    station = Station()
    yield station
    station.close()


def test_a_withdrawn_plug_puts_the_cable_back_on_the_wall(station):
    task = station.plug()
    station.run(1.0)
    station.charger.on_answer(answer(task))  # carry on
    assert station.charger.state == "moving_to_robot"
    station.charger.on_answer(answer(None))
    assert station.charger.state == "returning_cable"
    last = station.status.last(20)
    assert last["status"] == "failed" and "back to the wall" in last["message"]
    station.run(5.0)
    assert station.charger.state == "at_wall" and station.charger.serving is None


def test_a_plug_withdrawn_during_a_stop_is_undone_when_the_stop_is_released(station):
    station.plug()
    station.run(1.0)
    station.charger.on_answer(answer(None, stop=True))
    station.run(2.0)
    assert station.charger.state == "moving_to_robot"  # the arm holds still
    station.charger.on_answer(answer(None, stop=False))
    assert station.charger.state == "returning_cable"


def test_a_withdrawn_unplug_leaves_the_cable_in(station):
    station.plug()
    station.run(7.0)
    assert station.charger.state == "plugged"
    unplug = directive(21, "unplug_cable", {}, revision=21)
    station.charger.on_answer(answer(unplug))
    assert station.charger.state == "unplugging"
    station.charger.on_answer(answer(None))
    assert station.charger.state == "plugged"
    assert "stays in" in station.status.last(21)["message"]


def test_a_plug_that_succeeded_is_not_started_again_by_a_late_answer(station):
    task = station.plug()
    station.run(7.0)
    assert station.status.last(20)["status"] == "succeeded"
    station.charger.on_answer(answer(task))
    station.charger.on_answer(answer(None))
    assert station.charger.state == "plugged"
    assert station.status.statuses(20) == ["running", "succeeded"]


def test_a_joining_follower_reports_its_distance_at_most_once_a_second(rig):
    leader = M2MSocket("Arvaker")
    try:
        params = {"leader_m2m": leader.endpoint, "mode": "back", "lambda_m": 5.0}
        rig.robot.on_answer(answer(directive(5, "follow_leader", params)))
        lat, lon = rig.latlon(60.0, 0.0)  # a standing tractor far ahead: a long join
        for _ in range(50):
            send_pose(leader, rig.sock.address, lat, lon, 90.0, 0.0)
            time.sleep(0.001)
            rig.run(0.1)
        joining = [e for e in rig.status.entries if e["message"].startswith("joining")]
        assert 3 <= len(joining) <= 6, [e["message"] for e in joining]  # 5 s of joining
    finally:
        leader.close()
