"""The paper's reference point T_ref (equation 3) and the leader's state.

T_ref = (X_t + λ·cos(θ_t − β), Y_t + λ·sin(θ_t − β)), with β = +π/2 for
right, −π/2 for left and π for back. Table 2 of the paper prints β_r = 2π,
which would put the point λ ahead of the tractor; that is a misprint (the
text and the figures have the robot on the tractor's right).
"""

import math
from dataclasses import dataclass

MODES = ("back", "left", "right")
BETA_RAD = {"right": math.pi / 2, "left": -math.pi / 2, "back": math.pi}


@dataclass
class LeaderState:
    """The leader's pose and motion in UTM metres and radians (θ CCW from east)."""

    x: float
    y: float
    theta: float
    v: float = 0.0  # forward speed, m/s
    omega: float = 0.0  # yaw rate, rad/s, CCW positive


@dataclass
class RefPose:
    """A pose to track and its own motion (the feed-forward)."""

    x: float
    y: float
    theta: float
    vx: float = 0.0  # world velocity of the point, m/s
    vy: float = 0.0
    omega: float = 0.0  # rate of change of theta, rad/s

    @property
    def speed_along_mps(self) -> float:
        """The point's velocity projected on its own heading."""
        return self.vx * math.cos(self.theta) + self.vy * math.sin(self.theta)

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx, self.vy)


def check_mode(mode: str) -> str:
    if mode not in BETA_RAD:
        raise ValueError(f"unknown follow mode {mode!r}; expected one of {', '.join(MODES)}")
    return mode


def body_offset(mode: str, lambda_m: float) -> tuple[float, float]:
    """T_ref in the leader's frame (forward, left): λ·(cos β, −sin β)."""
    beta_rad = BETA_RAD[check_mode(mode)]
    return lambda_m * math.cos(beta_rad), -lambda_m * math.sin(beta_rad)


def reference_point(leader: LeaderState, mode: str, lambda_m: float) -> tuple[float, float]:
    """Equation (3) of the paper."""
    beta_rad = BETA_RAD[check_mode(mode)]
    return (
        leader.x + lambda_m * math.cos(leader.theta - beta_rad),
        leader.y + lambda_m * math.sin(leader.theta - beta_rad),
    )


def reference_pose(leader: LeaderState, mode: str, lambda_m: float) -> RefPose:
    """T_ref with the tractor's heading and the point's own velocity.

    A point fixed in the leader's frame at (f, l) moves at
    R(θ)·(v − ω·l, ω·f): for the side modes that is v ± λ·ω along the
    heading, the inside slot slower and the outside one faster.
    """
    forward_m, left_m = body_offset(mode, lambda_m)
    x, y = reference_point(leader, mode, lambda_m)
    along = leader.v - leader.omega * left_m
    across = leader.omega * forward_m
    c, s = math.cos(leader.theta), math.sin(leader.theta)
    return RefPose(x, y, leader.theta, c * along - s * across, s * along + c * across, leader.omega)


def to_body(pose_x: float, pose_y: float, theta: float, x: float, y: float) -> tuple[float, float]:
    """A world point in a frame at (pose_x, pose_y) heading theta: (forward, left)."""
    dx, dy = x - pose_x, y - pose_y
    c, s = math.cos(theta), math.sin(theta)
    return c * dx + s * dy, -s * dx + c * dy
