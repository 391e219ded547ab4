"""The robot tractor's state machine on the simulator, transition by transition."""

import logging
import math
import time

import pytest
from shapely.geometry import Point, Polygon

from agents.behaviours.base import TransitionRefused
from agents.behaviours.charger import ChargerBehaviour
from agents.behaviours.common import StationInfo
from agents.behaviours.robot import (
    CHARGING,
    FOLLOWING_LEADER,
    FOLLOWING_WAYPOINTS,
    GOING_TO_CHARGING_STATION,
    GOING_TO_FIELD,
    HOLDING,
    IDLE,
    STOPPED,
    RobotBehaviour,
)
from agents.clock import ManualClock
from agents.hardware.interface import FIX_FLOAT, Fix
from agents.hardware.sim import BatteryModel, SimVehicle
from agents.m2m import M2MSocket
from tests.agents.helpers import StatusRecorder, answer, directive, send_pose

START = (60.8707, 10.6108)


class Rig:
    def __init__(self, battery: BatteryModel | None = None, station: bool = False) -> None:
        self.clock = ManualClock()
        self.vehicle = SimVehicle("Alsvinn", *START, heading_deg=90.0, battery=battery, seed=3)
        self.frame = self.vehicle.frame
        self.x0, self.y0 = self.frame.to_xy(*START)
        self.sock = M2MSocket("Alsvinn")
        self.status = StatusRecorder()
        self.charger: ChargerBehaviour | None = None
        info = None
        if station:
            lat, lon = self.latlon(-5.0, 10.0)
            self.charger_sock = M2MSocket("ACS")
            self.charger = ChargerBehaviour(
                "ACS", self.charger_sock, StatusRecorder(), self.clock.now, lat=lat, lon=lon
            )
            info = StationInfo("ACS", lat, lon, self.charger_sock.address)
        self.robot = RobotBehaviour(
            "Alsvinn",
            self.vehicle,
            self.frame,
            self.sock,
            self.status,
            self.clock.now,
            limits=self.vehicle.limits,
            station=info,
        )
        self.max_speed = 0.0
        self.link_age_s = 0.0

    def latlon(self, east_m: float, north_m: float) -> tuple[float, float]:
        return self.frame.to_latlon(self.x0 + east_m, self.y0 + north_m)

    def route(self, *points_m: tuple[float, float]) -> list[list[float]]:
        return [list(self.latlon(e, n)) for e, n in points_m]

    def offset_m(self) -> tuple[float, float]:
        pose = self.vehicle.true_pose
        return pose.x - self.x0, pose.y - self.y0

    def run(self, seconds: float, dt: float = 0.05, until=None) -> None:
        for _ in range(round(seconds / dt)):
            self.vehicle.step(dt)
            self.clock.advance(dt)
            for message in self.sock.poll():
                self.robot.on_message(message)
            if self.charger is not None:
                for message in self.charger_sock.poll():
                    self.charger.on_message(message)
                self.charger.tick(dt, 0.0)
            self.robot.tick(dt, self.link_age_s)
            self.max_speed = max(self.max_speed, self.vehicle.speed_mps)
            if until is not None and until():
                return

    def close(self) -> None:
        self.sock.close()
        if hasattr(self, "charger_sock"):
            self.charger_sock.close()


@pytest.fixture
def rig():
    rig = Rig()
    yield rig
    rig.close()


def waypoints_task(rig: Rig, task_id: int = 1, revision: int = 1, **extra) -> dict:
    params = {
        "route_id": 1,
        "route_name": "test",
        "waypoints": rig.route((10, 0), (30, 0), (30, 15)),
        **extra,
    }
    return directive(task_id, "follow_waypoints", params, revision=revision)


def test_it_follows_waypoints_to_the_last_one_and_reports_success(rig, caplog):
    caplog.set_level(logging.INFO, logger="agents.behaviours")
    rig.robot.on_answer(answer(waypoints_task(rig)))
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    rig.run(90.0, until=lambda: rig.robot.state == IDLE)
    assert rig.robot.state == IDLE
    east, north = rig.offset_m()
    assert math.hypot(east - 30, north - 15) <= 0.6  # arrival tolerance 0.5 m + noise
    assert rig.status.statuses(1)[0] == "running" and rig.status.last(1)["status"] == "succeeded"
    assert rig.status.last(1)["progress"] == 1.0
    assert "idle -> following_waypoints" in caplog.text
    assert "following_waypoints -> idle" in caplog.text


def test_it_never_exceeds_the_farm_speed_limit(rig):
    rig.robot.on_answer(answer(waypoints_task(rig), max_speed_mps=1.0))
    rig.run(90.0, until=lambda: rig.robot.state == IDLE)
    assert rig.robot.state == IDLE and rig.max_speed <= 1.0 + 1e-6


def test_the_same_task_and_revision_is_started_once(rig):
    task = waypoints_task(rig)
    rig.robot.on_answer(answer(task))
    rig.run(2.0)
    rig.robot.on_answer(answer(task))
    assert [t.target for t in rig.robot.history] == [FOLLOWING_WAYPOINTS]
    assert rig.status.statuses(1).count("running") >= 1


def test_a_new_revision_replaces_the_task(rig):
    rig.robot.on_answer(answer(waypoints_task(rig)))
    rig.run(2.0)
    newer = waypoints_task(rig, revision=2, waypoints=rig.route((0, 5)))
    rig.robot.on_answer(answer(newer))
    rig.run(30.0, until=lambda: rig.robot.state == IDLE)
    assert rig.status.last(1)["revision"] == 2 and rig.status.last(1)["status"] == "succeeded"


def test_an_expired_directive_is_never_started(rig):
    rig.robot.on_answer(
        answer(directive(3, "follow_waypoints", {"waypoints": rig.route((10, 0))}, expires_in_s=-5))
    )
    rig.run(1.0)
    assert rig.robot.state == IDLE and rig.status.entries == []


def test_stop_is_obeyed_at_once_and_lifted_stop_resumes_the_same_task(rig):
    task = waypoints_task(rig)
    rig.robot.on_answer(answer(task))
    rig.run(5.0)
    rig.robot.on_answer(answer(task, stop=True))
    assert rig.robot.state == STOPPED and rig.robot.u_cmd == 0.0
    rig.run(4.0)
    assert rig.vehicle.speed_mps < 0.01
    rig.robot.on_answer(answer(task, stop=False))
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    rig.run(90.0, until=lambda: rig.robot.state == IDLE)
    assert rig.status.last(1)["status"] == "succeeded"


def test_a_lifted_stop_without_the_task_goes_idle(rig):
    rig.robot.on_answer(answer(waypoints_task(rig)))
    rig.run(2.0)
    rig.robot.on_answer(answer(None, stop=True))
    rig.robot.on_answer(answer(None, stop=False))
    assert rig.robot.state == IDLE and rig.robot.task is None


def test_losing_the_server_keeps_the_task_for_the_lease_then_holds_and_resumes(rig):
    rig.robot.on_answer(answer(waypoints_task(rig), lease_s=10.0))
    rig.link_age_s = 9.9
    rig.run(1.0)
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    rig.link_age_s = 10.1
    rig.run(0.05)
    assert rig.robot.state == HOLDING and rig.robot.sample()["extras"]["reason"] == "link_lost"
    rig.run(5.0)
    assert rig.vehicle.speed_mps < 0.01
    rig.link_age_s = 0.1
    rig.run(0.05)
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    rig.run(90.0, until=lambda: rig.robot.state == IDLE)
    assert rig.status.last(1)["status"] == "succeeded"


class FloatFix:
    """A pose source that has lost RTK: a float solution is never used for control."""

    def __init__(self, real) -> None:
        self.real = real
        self.degraded = False

    def fix(self) -> Fix:
        fix = self.real.fix()
        if not self.degraded:
            return fix
        return Fix(fix.lat, fix.lon, fix.heading_deg, fix.speed_mps, FIX_FLOAT, 0.0)


def test_without_an_rtk_fix_it_holds_and_reports_the_fix(rig):
    source = FloatFix(rig.vehicle.pose)
    rig.vehicle.pose = source
    rig.robot.on_answer(answer(waypoints_task(rig)))
    rig.run(3.0)
    source.degraded = True
    rig.run(0.05)
    sample = rig.robot.sample()
    assert rig.robot.state == HOLDING and sample["extras"]["reason"] == "no_rtk_fix"
    assert sample["extras"]["fix"] == "float" and sample["lat"] is not None
    source.degraded = False
    rig.run(0.05)
    assert rig.robot.state == FOLLOWING_WAYPOINTS


def test_it_halts_before_the_farm_fence_and_says_why(rig):
    fence_m = [(-20, -20), (40, -20), (40, 20), (-20, 20)]
    fence = [list(rig.latlon(e, n)) for e, n in fence_m]
    outside = directive(4, "follow_waypoints", {"waypoints": rig.route((80, 0))})
    rig.robot.on_answer(answer(outside, farm_boundary=fence))
    inside = Polygon(fence_m)
    worst = 0.0
    for _ in range(120):
        rig.run(0.5)
        worst = max(worst, rig.offset_m()[0])
        assert inside.contains(Point(rig.offset_m()))
    assert rig.robot.state == HOLDING
    assert rig.robot.sample()["extras"]["reason"] == "farm_boundary"
    last = rig.status.last(4)
    assert last["status"] == "failed" and "farm boundary" in last["message"]
    assert 30.0 < worst < 40.0  # it drove most of the way, then stopped inside


def test_a_follower_halts_when_the_leader_stream_is_stale_and_resumes_by_itself(rig):
    leader = M2MSocket("Arvaker")
    try:
        params = {
            "leader_id": 1,
            "leader_name": "Arvaker",
            "leader_m2m": leader.endpoint,
            "mode": "back",
            "lambda_m": 5.0,
            "controller": "default",
        }
        rig.robot.on_answer(answer(directive(5, "follow_leader", params)))
        assert rig.robot.state == FOLLOWING_LEADER
        lead_east = 8.0

        def stream(seconds: float) -> None:
            nonlocal lead_east
            for _ in range(round(seconds / 0.1)):
                lead_east += 0.15
                lat, lon = rig.latlon(lead_east, 0.0)
                send_pose(leader, rig.sock.address, lat, lon, 90.0, 1.5)
                time.sleep(0.001)
                rig.run(0.1)

        stream(10.0)
        assert rig.vehicle.speed_mps > 0.5 and not rig.robot.waiting_for_leader
        rig.run(0.9)
        assert rig.robot.u_cmd > 0.0  # still within the 1 s link timeout
        rig.run(0.2)
        assert rig.robot.waiting_for_leader and rig.robot.u_cmd == 0.0
        rig.run(4.0)
        assert rig.vehicle.speed_mps < 0.01
        assert rig.robot.state == FOLLOWING_LEADER
        stream(2.0)
        assert not rig.robot.waiting_for_leader and rig.robot.u_cmd > 0.0
        assert any(m.type == "subscribe" for m in leader.poll())
    finally:
        leader.close()


def test_a_follower_never_drives_into_its_leader(rig):
    """Its slot is on the far side of the tractor: the straight way there is through it."""
    leader = M2MSocket("Arvaker")
    try:
        params = {
            "leader_id": 1,
            "leader_name": "Arvaker",
            "leader_m2m": leader.endpoint,
            "mode": "back",
            "lambda_m": 5.0,
            "controller": "default",
        }
        rig.robot.on_answer(answer(directive(8, "follow_leader", params)))
        closest, halted = math.inf, False
        # A standing tractor 8 m ahead facing the robot: its back slot is 13 m ahead.
        lat, lon = rig.latlon(8.0, 0.0)
        for _ in range(150):
            send_pose(leader, rig.sock.address, lat, lon, 270.0, 0.0)
            time.sleep(0.001)
            rig.run(0.1)
            east, north = rig.offset_m()
            closest = min(closest, math.hypot(east - 8.0, north))
            halted = halted or rig.robot.sample()["extras"]["too_close_to_leader"]
        assert halted and closest > 2.0
    finally:
        leader.close()


def test_follow_leader_without_a_leader_endpoint_fails_clearly(rig):
    params = {"leader_name": "Arvaker", "leader_m2m": None, "mode": "left", "lambda_m": 5}
    rig.robot.on_answer(answer(directive(6, "follow_leader", params)))
    assert rig.robot.state == IDLE
    assert "no m2m endpoint" in rig.status.last(6)["message"]


def test_a_command_the_robot_cannot_do_fails_clearly(rig):
    rig.robot.on_answer(answer(directive(7, "plug_cable", {})))
    assert rig.robot.state == IDLE
    assert rig.status.last(7) == {
        "task_id": 7,
        "revision": 1,
        "status": "failed",
        "progress": 0.0,
        "message": "a robot tractor cannot do 'plug_cable'",
    }


def test_refused_transitions_raise_and_leave_the_state_alone(rig):
    rig.robot.on_answer(answer(waypoints_task(rig)))
    with pytest.raises(TransitionRefused, match="following_waypoints to charging"):
        rig.robot.go(CHARGING, "test")
    assert rig.robot.state == FOLLOWING_WAYPOINTS
    assert not RobotBehaviour.TRANSITIONS["error"] >= {"holding"}


def test_low_battery_parks_the_task_charges_and_resumes_it():
    battery = BatteryModel(level=26.0, drain_pct_per_m=0.05, charge_pct_per_s=2.0)
    rig = Rig(battery=battery, station=True)
    try:
        route = rig.route((10, 0), (60, 0), (60, 10), (10, 10))
        rig.robot.on_answer(answer(directive(8, "follow_waypoints", {"waypoints": route})))
        rig.run(120.0, until=lambda: rig.robot.state == GOING_TO_CHARGING_STATION)
        assert rig.robot.state == GOING_TO_CHARGING_STATION
        parked_progress = rig.robot.visit.parked.done_before
        assert 0.1 < parked_progress < 0.9
        rig.run(120.0, until=lambda: rig.vehicle.battery.plugged)
        assert rig.robot.state == CHARGING and rig.charger.state == "plugged"
        east, north = rig.offset_m()
        assert math.hypot(east + 5, north - 10) < 1.0  # parked at the station
        rig.run(120.0, until=lambda: rig.robot.state == FOLLOWING_WAYPOINTS)
        assert rig.robot.state == FOLLOWING_WAYPOINTS
        assert rig.vehicle.battery.level_pct() >= 89.0 and not rig.vehicle.battery.plugged
        rig.run(200.0, until=lambda: rig.robot.state == IDLE)
        assert rig.status.last(8)["status"] == "succeeded"
        states = [t.target for t in rig.robot.history]
        assert states == [
            FOLLOWING_WAYPOINTS,
            GOING_TO_CHARGING_STATION,
            CHARGING,
            FOLLOWING_WAYPOINTS,
            IDLE,
        ]
        progress = [e["progress"] for e in rig.status.entries if e["task_id"] == 8]
        assert progress == sorted(progress)  # resuming never goes back to zero
    finally:
        rig.close()


def test_plugged_by_the_farmer_it_charges_to_the_target_and_asks_to_be_unplugged():
    battery = BatteryModel(level=50.0, charge_pct_per_s=5.0)
    rig = Rig(battery=battery, station=True)
    try:
        robot_endpoint = rig.sock.endpoint
        params = {"robot_name": "Alsvinn", "robot_m2m": robot_endpoint}
        rig.charger.on_answer(answer(directive(20, "plug_cable", params)))
        rig.run(10.0, until=lambda: rig.robot.state == CHARGING)
        assert rig.robot.state == CHARGING and rig.vehicle.battery.plugged
        rig.run(60.0, until=lambda: rig.robot.state == IDLE)
        assert rig.robot.state == IDLE and rig.vehicle.battery.level_pct() >= 89.0
        assert rig.charger.state in ("returning_cable", "at_wall")
    finally:
        rig.close()


def test_go_to_field_drives_the_route_to_the_entry_and_goes_idle(rig):
    params = {"field_id": 1, "field_name": "Storåker", "waypoints": rig.route((15, 0), (25, 5))}
    rig.robot.on_answer(answer(directive(30, "go_to_field", params)))
    assert rig.robot.state == GOING_TO_FIELD
    rig.run(60.0, until=lambda: rig.robot.state == IDLE)
    assert rig.status.last(30)["status"] == "succeeded"
    east, north = rig.offset_m()
    assert math.hypot(east - 25, north - 5) <= 0.6


def test_a_stop_while_charging_keeps_the_cable_and_resumes_charging():
    rig = Rig(battery=BatteryModel(level=24.0, charge_pct_per_s=2.0), station=True)
    try:
        rig.robot.on_answer(answer(None))
        rig.run(60.0, until=lambda: rig.vehicle.battery.plugged)
        rig.robot.on_answer(answer(None, stop=True))
        assert rig.robot.state == STOPPED
        rig.robot.on_answer(answer(None, stop=False))
        assert rig.robot.state == CHARGING
        rig.run(60.0, until=lambda: rig.robot.state == IDLE)
        assert rig.vehicle.battery.level_pct() >= 89.0
    finally:
        rig.close()


def test_a_station_that_never_answers_puts_the_robot_in_error_with_the_reason():
    rig = Rig(battery=BatteryModel(level=24.0), station=True)
    rig.charger = None  # the station's agent is down: its socket hears, nobody answers
    try:
        rig.robot.on_answer(answer(None))
        rig.run(120.0, until=lambda: rig.robot.state == "error")
        assert rig.robot.state == "error"
        assert rig.robot.sample()["extras"]["reason"] == "charging_failed"
        assert rig.robot.history[-1].reason == "ACS did not answer the plug request"
        requests = [m.type for m in rig.charger_sock.poll()]
        assert requests.count("plug_request") >= 15 and requests[-1] == "unplug_request"
    finally:
        rig.close()


def test_a_follower_uses_the_poses_time_it_predicts_the_tractor_to_its_own_now(rig):
    """The pose stream says where the tractor was half a second ago: the robot aims
    where it is now (its speed times the pose's age further on)."""
    leader = M2MSocket("Arvaker", wall=lambda: time.time() - 0.5)  # stamps 0.5 s old
    try:
        params = {
            "leader_id": 1,
            "leader_name": "Arvaker",
            "leader_m2m": leader.endpoint,
            "mode": "back",
            "lambda_m": 5.0,
            "controller": "default",
        }
        rig.robot.on_answer(answer(directive(9, "follow_leader", params)))
        lat, lon = rig.latlon(8.0, 0.0)
        true_east = rig.frame.true_from_theta(0.0, lat, lon)
        # grid east, as the true heading a receiver there reports
        send_pose(leader, rig.sock.address, lat, lon, true_east, 2.0)
        time.sleep(0.01)
        rig.run(0.05)
        ahead = rig.robot.task.follow.leader_now
        assert ahead is not None
        assert ahead.x - (rig.x0 + 8.0) == pytest.approx(2.0 * 0.5, abs=0.06)
        assert ahead.y - rig.y0 == pytest.approx(0.0, abs=0.01)  # due grid east: converted
    finally:
        leader.close()


def test_the_implement_works_on_a_plans_rows_and_not_in_its_turns(rig):
    row, back = rig.route((10, 0), (40, 0)), rig.route((40, 6), (10, 6))
    task = waypoints_task(rig)
    task["params"] |= {
        "waypoints": rig.route((10, 0), (40, 0), (40, 6), (10, 6)),
        "working_legs": [row, back],
    }
    rig.robot.on_answer(answer(task, lease_s=10.0))
    seen: list[tuple[float, float, bool]] = []

    def note() -> bool:
        east, north = rig.offset_m()
        seen.append((east, north, rig.robot.sample()["extras"]["working"]))
        return False

    rig.run(12.0, until=note)
    # Held half-way along the first row, it goes on working once it drives on.
    rig.link_age_s = 10.1
    rig.run(3.0)
    assert rig.robot.sample()["extras"]["working"] is False
    rig.link_age_s = 0.1
    rig.run(90.0, until=lambda: note() or rig.robot.state == IDLE)
    on_rows = [w for e, n, w in seen if 15 < e < 35 and (abs(n) < 0.3 or abs(n - 6) < 0.3)]
    in_turn = [w for e, n, w in seen if e > 36 and 1.5 < n < 4.5]
    assert on_rows and all(on_rows)
    assert in_turn and not any(in_turn)
    assert rig.robot.sample()["extras"]["working"] is False  # done: idle


def test_without_working_legs_the_robot_does_not_say(rig):
    rig.robot.on_answer(answer(waypoints_task(rig)))
    rig.run(2.0)
    assert rig.robot.sample()["extras"]["working"] is False
