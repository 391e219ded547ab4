"""A ROS robot and an NMEA tractor at Apelsvoll on a 150 m route due (true) east.

Both give true headings, as their hardware does: the simulated ROS robot
publishes its yaw from true east (REP 103), the tractor's receiver an HDT.
The UTM grid at Apelsvoll is turned 1.41° from true north, so a heading taken
for a grid one puts a robot 7.4 cm beside a waypoint route (3 m look-ahead ×
tan 1.41°) and its side slot 17 cm off (7 m × tan 1.41°). With the
adapter's configuration as shipped (no offset set by hand) both stay within
2 cm.
"""

from __future__ import annotations

import math
import time

from pynmeagps import GET, NMEAMessage
from pyproj import Geod

from agents.behaviours.robot import FOLLOWING_LEADER, FOLLOWING_WAYPOINTS, IDLE
from agents.behaviours.tractor import TractorBehaviour
from agents.control.reference import to_body
from agents.hardware.nmea import NmeaState
from agents.m2m import M2MSocket
from tests.agents.helpers import answer, directive
from tests.agents.ros.test_behaviours_on_ros import START, RosRig

GEOD = Geod(ellps="WGS84")
ROUTE_M = 150.0
TRACTOR_MPS = 6.0 / 3.6


def due_east(lat: float, lon: float, metres: float) -> tuple[float, float, float]:
    """The point `metres` due east along the geodesic, and the true heading there."""
    lon2, lat2, back_az = GEOD.fwd(lon, lat, 90.0, metres)
    return lat2, lon2, (back_az + 180.0) % 360.0


def cross_track_m(rig: RosRig, start: tuple[float, float], end: tuple[float, float]) -> float:
    """The robot's true position left of the line start -> end (metres, grid)."""
    (x0, y0), (x1, y1) = (rig.frame.to_xy(*start), rig.frame.to_xy(*end))
    theta = math.atan2(y1 - y0, x1 - x0)
    pose = rig.body.pose
    return to_body(x0, y0, theta, pose.x, pose.y)[1]


def test_a_ros_robot_drives_a_route_due_east_within_2_cm():
    rig = RosRig(noise_m=0.0)
    try:
        rig.run(0.5)
        end = due_east(*START, ROUTE_M)[:2]
        route = [[*START], [*due_east(*START, ROUTE_M / 2)[:2]], [*end]]
        rig.edge.on_answer(answer(directive(1, "follow_waypoints", {"waypoints": route})))
        assert rig.edge.state == FOLLOWING_WAYPOINTS
        worst = 0.0
        for _ in range(round(150.0 / 0.05)):
            rig.run(0.05)
            worst = max(worst, abs(cross_track_m(rig, START, end)))
            if rig.edge.state == IDLE:
                break
        assert rig.status.last(1)["status"] == "succeeded"
        assert worst < 0.02, f"{worst * 100:.1f} cm beside the route"
    finally:
        rig.close()


class NmeaTractor:
    """The manned tractor with a real receiver's NMEA: GGA, VTG and a true HDT at 10 Hz."""

    def __init__(self, rig: RosRig, start: tuple[float, float]) -> None:
        self.start = start
        self.nmea = NmeaState(rig.clock.now)
        self.sock = M2MSocket("Arvaker", wall=rig.clock.wall)
        hardware = type("Gnss", (), {"pose": self.nmea, "drive": None, "battery": None})()
        self.behaviour = TractorBehaviour(
            "Arvaker", hardware, rig.frame, self.sock, rig.clock.now, scripted=False
        )
        self.driven_m = 0.0
        self.speed_mps = 0.0

    def step(self, dt: float) -> None:
        self.speed_mps = min(TRACTOR_MPS, self.speed_mps + 0.3 * dt)  # the driver sets off
        self.driven_m = min(ROUTE_M, self.driven_m + self.speed_mps * dt)
        lat, lon, heading = due_east(*self.start, self.driven_m)
        for msg in (
            NMEAMessage("GN", "GGA", GET, lat=lat, lon=lon, quality=4, hpnmeamode=1),
            NMEAMessage("GN", "VTG", GET, cogt=heading, sogk=self.speed_mps * 3.6),
            NMEAMessage("GN", "HDT", GET, headingT=round(heading, 4)),
        ):
            self.nmea.feed_line(msg.serialize())
        for message in self.sock.poll():
            self.behaviour.on_message(message)
        self.behaviour.tick(dt, 0.0)


def test_a_ros_robot_keeps_its_slot_beside_an_nmea_tractor_due_east_within_2_cm():
    rig = RosRig(noise_m=0.0, m2m_on_test_clock=True)
    lon, lat, _ = GEOD.fwd(START[1], START[0], 0.0, 7.0)  # the tractor 7 m (true) north
    tractor = NmeaTractor(rig, (lat, lon))
    try:
        rig.run(0.5)
        params = {
            "leader_id": 1,
            "leader_name": "Arvaker",
            "leader_m2m": tractor.sock.endpoint,
            "mode": "right",
            "lambda_m": 7.0,
            "controller": "default",
        }
        rig.edge.on_answer(answer(directive(5, "follow_leader", params)))
        assert rig.edge.state == FOLLOWING_LEADER
        end = due_east(*tractor.start, ROUTE_M)[:2]
        errors = []
        while tractor.driven_m < ROUTE_M:
            for _ in range(2):  # 20 Hz ticks, 10 Hz fixes and poses
                tractor.step(0.05)
                time.sleep(0.0005)  # the datagrams cross the loopback
                rig.run(0.05)
            (x0, y0), (x1, y1) = rig.frame.to_xy(*tractor.start), rig.frame.to_xy(*end)
            theta = math.atan2(y1 - y0, x1 - x0)
            pose = rig.body.pose
            along_m, left_m = to_body(x0, y0, theta, pose.x, pose.y)
            errors.append((tractor.driven_m, along_m - tractor.driven_m, left_m + 7.0))
        # Both set off from rest; at the end the tractor stops dead. (The 2-4 cm ahead
        # that remain are this loop's: it hears a subscribe a tick late, which the
        # clock offset takes for 25 ms of clock.)
        settled = [e for e in errors if 20.0 < e[0] < ROUTE_M - 1.0]
        worst_cross = max(abs(cross) for _, _, cross in errors)
        worst_along = max(abs(along) for _, along, _ in settled)
        assert rig.robot.follower.slot_error_m < 0.05
        assert worst_cross < 0.02, f"{worst_cross * 100:.1f} cm off the slot's line"
        assert worst_along < 0.05, f"{worst_along * 100:.1f} cm ahead of or behind the slot"
    finally:
        tractor.sock.close()
        rig.close()
