"""The simulated ROS robot's body: the agents' DiffDrive kinematics and a battery.

Kept free of ROS so it is tested under any Python; agents.ros.sim_robot puts
it on ROS topics. It behaves like a real base controller in one way that
matters for safety tests: a Twist older than `cmd_timeout_s` counts as zero.
"""

from __future__ import annotations

import math
import random

from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.geo import UtmFrame, compass_to_theta

DRAIN_PCT_PER_M = 0.02
DRAIN_PCT_PER_S = 0.002


class SimRobotModel:
    def __init__(
        self,
        lat: float,
        lon: float,
        heading_deg: float,
        limits: Limits | None = None,
        battery_pct: float = 100.0,
        cmd_timeout_s: float = 0.5,
        noise_m: float = 0.0,
        seed: int | None = None,
    ) -> None:
        self.frame = UtmFrame.around(lat, lon)
        self.origin_xy = self.frame.to_xy(lat, lon)
        theta = self.frame.theta_from_true(heading_deg, lat, lon)  # a true heading to start
        self.body = DiffDrive(Pose(*self.origin_xy, theta), limits or Limits())
        self.battery_pct = battery_pct
        self.cmd_timeout_s = cmd_timeout_s
        self.noise_m = noise_m
        self._rng = random.Random(seed)
        self._u_cmd, self._r_cmd, self._cmd_at = 0.0, 0.0, -math.inf
        self.odometer_m = 0.0

    def on_twist(self, u_mps: float, r_rps: float, now: float) -> None:
        if math.isfinite(u_mps) and math.isfinite(r_rps):
            self._u_cmd, self._r_cmd, self._cmd_at = u_mps, r_rps, now

    def step(self, dt_s: float, now: float) -> None:
        fresh = now - self._cmd_at <= self.cmd_timeout_s
        u, r = (self._u_cmd, self._r_cmd) if fresh else (0.0, 0.0)
        before = self.body.pose
        after = self.body.step(u, r, dt_s)
        moved_m = math.hypot(after.x - before.x, after.y - before.y)
        self.odometer_m += moved_m
        drain = DRAIN_PCT_PER_M * moved_m + DRAIN_PCT_PER_S * dt_s
        self.battery_pct = max(0.0, self.battery_pct - drain)

    @property
    def pose(self) -> Pose:
        return self.body.pose

    def latlon(self) -> tuple[float, float]:
        """The GNSS antenna's reading: the true position with RTK-like noise."""
        pose = self.body.pose
        dx = self._rng.gauss(0.0, self.noise_m) if self.noise_m > 0 else 0.0
        dy = self._rng.gauss(0.0, self.noise_m) if self.noise_m > 0 else 0.0
        return self.frame.to_latlon(pose.x + dx, pose.y + dy)

    def odom_xy(self) -> tuple[float, float]:
        """Position in the odom frame: metres from where the robot started, east and north
        by the same (true) axes as the yaw, so the grid offset is turned by -γ."""
        dx, dy = self.body.pose.x - self.origin_xy[0], self.body.pose.y - self.origin_xy[1]
        gamma = math.radians(self.frame.convergence_deg(*self.frame.to_latlon(*self.origin_xy)))
        c, s = math.cos(gamma), math.sin(gamma)
        return c * dx + s * dy, -s * dx + c * dy

    @property
    def heading_deg(self) -> float:
        """The true compass heading (what a dual-antenna receiver reads)."""
        pose = self.body.pose
        return self.frame.true_from_theta(pose.theta, *self.frame.to_latlon(pose.x, pose.y))

    @property
    def yaw_rad(self) -> float:
        """REP 103 yaw: counter-clockwise from TRUE east, as an Imu or Odometry carries it."""
        return compass_to_theta(self.heading_deg)

    @property
    def speed_mps(self) -> float:
        return float(self.body.u)

    @property
    def yaw_rate_rps(self) -> float:
        return float(self.body.r)
