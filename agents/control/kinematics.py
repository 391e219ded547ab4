"""Differential-drive (unicycle) kinematics of the robot tractor with its limits.

The simulated robot and the controllers share this model: a controller that
knows the limits can stay inside them instead of being surprised by them.
"""

import math
from dataclasses import dataclass

from agents.geo import wrap_angle

# Integrate in slices no longer than this, so a large dt (a slow control loop)
# still sees the actuator lag and acceleration limit as the vehicle would.
_MAX_SLICE_S = 0.02


@dataclass
class Pose:
    """UTM metres; theta in radians counter-clockwise from east."""

    x: float
    y: float
    theta: float


@dataclass
class Limits:
    max_speed_mps: float = 1.8
    max_accel_mps2: float = 0.8
    max_yaw_rate_rps: float = 0.6
    lag_s: float = 0.25  # time constant of the first-order actuator lag
    # A halt (u = 0) brakes at this, harder than the acceleration a drive uses; None: the
    # same. The controllers still plan with max_accel_mps2, so a halt stops short of
    # where they expect it to.
    halt_decel_mps2: float | None = None

    @property
    def min_speed_mps(self) -> float:
        """Reverse is allowed, at half the forward limit."""
        return -0.5 * self.max_speed_mps


def clamp(value: float, low: float, high: float) -> float:
    return max(low, min(high, value))


def clamp_command(u_mps: float, r_rps: float, limits: Limits) -> tuple[float, float]:
    """Clamp a command to the speed and yaw-rate limits, each on its own."""
    u_mps = clamp(u_mps, limits.min_speed_mps, limits.max_speed_mps)
    r_rps = clamp(r_rps, -limits.max_yaw_rate_rps, limits.max_yaw_rate_rps)
    return u_mps, r_rps


def integrate_arc(pose: Pose, u_mps: float, r_rps: float, dt_s: float) -> Pose:
    """Exact unicycle motion at constant (u, r) for dt_s."""
    dtheta = r_rps * dt_s
    if abs(dtheta) < 1e-9:
        x = pose.x + u_mps * dt_s * math.cos(pose.theta)
        y = pose.y + u_mps * dt_s * math.sin(pose.theta)
    else:
        radius_m = u_mps / r_rps
        x = pose.x + radius_m * (math.sin(pose.theta + dtheta) - math.sin(pose.theta))
        y = pose.y - radius_m * (math.cos(pose.theta + dtheta) - math.cos(pose.theta))
    return Pose(x, y, wrap_angle(pose.theta + dtheta))


class DiffDrive:
    """A robot tractor: commanded (u, r) in, pose out, within its limits."""

    def __init__(self, pose: Pose, limits: Limits) -> None:
        self.pose = Pose(pose.x, pose.y, pose.theta)
        self.limits = limits
        self.u = 0.0  # actual linear speed, m/s
        self.r = 0.0  # actual yaw rate, rad/s

    def step(self, u_cmd: float, r_cmd: float, dt: float) -> Pose:
        """Advance dt seconds under the command; return the new pose."""
        if dt <= 0.0:
            return Pose(self.pose.x, self.pose.y, self.pose.theta)
        u_cmd, r_cmd = clamp_command(u_cmd, r_cmd, self.limits)
        slices = max(1, math.ceil(dt / _MAX_SLICE_S - 1e-9))
        slice_s = dt / slices
        for _ in range(slices):
            self._step_slice(u_cmd, r_cmd, slice_s)
        return Pose(self.pose.x, self.pose.y, self.pose.theta)

    def _step_slice(self, u_cmd: float, r_cmd: float, dt: float) -> None:
        u_old, r_old = self.u, self.r
        self.u = self._lagged(u_old, u_cmd, dt, self._accel_mps2(u_cmd) * dt)
        self.r = self._lagged(r_old, r_cmd, dt, math.inf)
        self.u, self.r = clamp_command(self.u, self.r, self.limits)
        # Midpoint speeds: second-order accurate while the actuators move.
        u_ground, r_ground = self.ground_motion(0.5 * (u_old + self.u), 0.5 * (r_old + self.r))
        self.pose = integrate_arc(self.pose, u_ground, r_ground, dt)

    def _accel_mps2(self, u_cmd: float) -> float:
        halt = self.limits.halt_decel_mps2
        return halt if u_cmd == 0.0 and halt is not None else self.limits.max_accel_mps2

    def ground_motion(self, u_mps: float, r_rps: float) -> tuple[float, float]:
        """How the wheels' (u, r) move the vehicle over the ground: exactly, here; a
        scenario's slipping robot says otherwise."""
        return u_mps, r_rps

    def _lagged(self, actual: float, command: float, dt: float, max_change: float) -> float:
        lag_s = self.limits.lag_s
        gain = 1.0 if lag_s <= 0.0 else 1.0 - math.exp(-dt / lag_s)
        change = clamp(gain * (command - actual), -max_change, max_change)
        return actual + change
