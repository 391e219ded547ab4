"""The agents' robot behaviour, unchanged, on RosHardware: a simulated robot's body is put
on (fake, in-process) ROS messages, and the behaviour's commands come back as cmd_vel."""

from __future__ import annotations

import math
import time

import pytest

from agents.behaviours.charger import ChargerBehaviour
from agents.behaviours.common import StationInfo
from agents.behaviours.robot import (
    CHARGING,
    FOLLOWING_LEADER,
    FOLLOWING_WAYPOINTS,
    GOING_TO_CHARGING_STATION,
    HOLDING,
    IDLE,
    RobotBehaviour,
)
from agents.clock import ManualClock
from agents.m2m import M2MSocket
from agents.ros.adapter import RosEdgeBehaviour
from agents.ros.config import RosConfig, kinematic_limits
from agents.ros.hardware import RosHardware
from agents.ros.sim_model import SimRobotModel
from tests.agents.helpers import StatusRecorder, answer, directive, send_pose
from tests.agents.ros import messages as m

START = (60.8707, 10.6108)
WALL = 1_797_000_000.0
CHARGE_PCT_PER_S = 2.0


class RosRig:
    """A robot body behind ROS topics, the adapter's hardware, and the robot behaviour."""

    def __init__(
        self,
        battery_pct: float = 100.0,
        station: bool = False,
        noise_m: float = 0.02,
        m2m_on_test_clock: bool = False,
    ) -> None:
        self.clock = ManualClock(wall_start=WALL)
        self.config = RosConfig()
        self.body = SimRobotModel(
            *START, heading_deg=90.0, battery_pct=battery_pct, noise_m=noise_m, seed=5
        )
        self.hw = RosHardware(self.config, now=self.clock.now, ros_now=self.clock.wall)
        self.frame = self.body.frame
        self.x0, self.y0 = self.body.origin_xy
        # Poses' times on the test's clock, when the leader's are too (the test runs
        # faster than real time, so the real clock would say every pose is brand new).
        self.sock = M2MSocket("Alsvinn", wall=self.clock.wall if m2m_on_test_clock else None)
        self.status = StatusRecorder()
        self.publishing = True
        self.link_age_s = 0.0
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
            self.hw,
            self.frame,
            self.sock,
            self.status,
            self.clock.now,
            limits=kinematic_limits(self.config),
            station=info,
        )
        self.edge = RosEdgeBehaviour(self.robot, self.hw)
        self.sent: list[tuple[float, float]] = []

    def latlon(self, east_m: float, north_m: float) -> tuple[float, float]:
        return self.frame.to_latlon(self.x0 + east_m, self.y0 + north_m)

    def route(self, *points_m: tuple[float, float]) -> list[list[float]]:
        return [list(self.latlon(e, n)) for e, n in points_m]

    def offset_m(self) -> tuple[float, float]:
        return self.body.pose.x - self.x0, self.body.pose.y - self.y0

    def publish(self) -> None:
        """What the robot's drivers would publish now."""
        stamp = self.clock.wall()
        sensors = self.hw.sensors
        sensors.on_fix(m.navsatfix(*self.body.latlon(), stamp_s=stamp))
        sensors.on_imu(m.imu(self.body.yaw_rad, stamp_s=stamp))  # REP 103: from true east
        sensors.on_odometry(m.odometry(self.body.speed_mps, self.body.yaw_rate_rps, stamp_s=stamp))
        status = 1 if self.hw.battery.plugged else 2
        sensors.on_battery(m.battery(self.body.battery_pct / 100.0, status=status))

    def run(self, seconds: float, dt: float = 0.05, until=None) -> None:
        for _ in range(round(seconds / dt)):
            u, r, _ = self.hw.ros_drive.cmd_vel()  # what goes out on /cmd_vel
            self.sent.append((u, r))
            self.body.on_twist(u, r, self.clock.now())
            self.body.step(dt, self.clock.now())
            if self.hw.battery.plugged:
                self.body.battery_pct = min(100.0, self.body.battery_pct + CHARGE_PCT_PER_S * dt)
            self.clock.advance(dt)
            if self.publishing:
                self.publish()
            self._exchange(dt)
            self.edge.tick(dt, self.link_age_s)
            if until is not None and until():
                return

    def _exchange(self, dt: float) -> None:
        for message in self.sock.poll():
            self.edge.on_message(message)
        if self.charger is not None:
            for message in self.charger_sock.poll():
                self.charger.on_message(message)
            self.charger.tick(dt, 0.0)

    def close(self) -> None:
        self.sock.close()
        if self.charger is not None:
            self.charger_sock.close()


@pytest.fixture
def rig():
    rig = RosRig()
    rig.run(0.5)
    yield rig
    rig.close()


def waypoints(rig: RosRig, task_id: int = 1) -> dict:
    route = rig.route((10, 0), (30, 0), (30, 15))
    return directive(task_id, "follow_waypoints", {"route_id": 1, "waypoints": route})


def test_a_ros_robot_follows_waypoints_to_the_last_one(rig):
    rig.edge.on_answer(answer(waypoints(rig)))
    assert rig.edge.state == FOLLOWING_WAYPOINTS
    rig.run(60.0, until=lambda: rig.edge.state == IDLE)
    assert rig.status.last(1)["status"] == "succeeded"
    east, north = rig.offset_m()
    assert math.hypot(east - 30, north - 15) < 1.5
    assert max(u for u, _ in rig.sent) <= rig.config.limits.max_speed_mps


def test_silent_sensors_hold_the_robot_at_zero_velocity_and_it_resumes_when_they_return(rig):
    rig.edge.on_answer(answer(waypoints(rig)))
    rig.run(8.0)
    assert rig.body.speed_mps > 1.0
    rig.publishing = False
    rig.run(0.55)
    assert rig.sent[-1] == (0.0, 0.0)  # within one timeout plus a tick
    assert rig.edge.state == HOLDING and rig.robot.reason == "no_rtk_fix"
    sample = rig.edge.sample()
    assert sample["state"] == HOLDING and "fix" in sample["extras"]["ros_hold"]
    rig.run(5.0)
    assert rig.body.speed_mps < 0.01 and set(rig.sent[-80:]) == {(0.0, 0.0)}
    rig.publishing = True
    rig.run(60.0, until=lambda: rig.edge.state == IDLE)
    assert rig.status.last(1)["status"] == "succeeded"


def test_an_idle_robot_whose_sensors_fall_silent_is_reported_holding(rig):
    assert rig.edge.sample()["state"] == IDLE
    rig.publishing = False
    rig.run(1.0)
    sample = rig.edge.sample()
    assert rig.edge.state == HOLDING and sample["state"] == HOLDING
    assert sample["extras"]["reason"] == "ros_sensors_silent"
    assert rig.robot.state == IDLE  # the behaviour itself is untouched
    rig.publishing = True
    rig.run(0.2)
    assert rig.edge.sample()["state"] == IDLE


def test_losing_the_server_holds_a_ros_robot_after_the_lease(rig):
    rig.edge.on_answer(answer(waypoints(rig)))
    rig.run(3.0)
    rig.link_age_s = 11.0
    rig.run(0.1)
    assert rig.edge.state == HOLDING and rig.robot.reason == "link_lost"
    rig.run(4.0)
    assert rig.body.speed_mps < 0.01
    rig.link_age_s = 0.0
    rig.run(0.1)
    assert rig.edge.state == FOLLOWING_WAYPOINTS


def test_a_ros_robot_follows_a_leader_streaming_its_pose(rig):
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
        rig.edge.on_answer(answer(directive(5, "follow_leader", params)))
        assert rig.edge.state == FOLLOWING_LEADER
        lead_east = 8.0
        for _ in range(250):
            lead_east += 0.15
            lat, lon = rig.latlon(lead_east, 0.0)
            send_pose(leader, rig.sock.address, lat, lon, 90.0, 1.5)
            time.sleep(0.001)
            rig.run(0.1)
        east, north = rig.offset_m()
        assert rig.body.speed_mps > 0.5 and abs(north) < 1.0
        assert abs((lead_east - east) - 5.0) < 2.0  # about lambda behind the leader
    finally:
        leader.close()


def test_a_ros_robot_on_low_battery_charges_and_resumes_its_task():
    rig = RosRig(battery_pct=26.0, station=True)
    try:
        rig.body.battery_pct = 26.0
        route = rig.route((10, 0), (60, 0), (60, 10), (10, 10))
        rig.run(0.5)
        rig.edge.on_answer(answer(directive(8, "follow_waypoints", {"waypoints": route})))
        rig.run(300.0, until=lambda: rig.edge.state == GOING_TO_CHARGING_STATION)
        assert rig.edge.state == GOING_TO_CHARGING_STATION
        rig.run(120.0, until=lambda: rig.hw.battery.plugged)
        assert rig.edge.state == CHARGING and rig.charger.state == "plugged"
        rig.run(120.0, until=lambda: rig.edge.state == FOLLOWING_WAYPOINTS)
        assert rig.hw.battery.level_pct() >= 89.0
        rig.run(200.0, until=lambda: rig.edge.state == IDLE)
        assert rig.status.last(8)["status"] == "succeeded"
    finally:
        rig.close()
