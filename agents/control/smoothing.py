"""Light observers for GNSS noise: predict with the motion model, correct a little.

Each 10 Hz fix carries ~2 cm of noise on position and ~0.3° on heading; at
λ = 7 m the heading noise alone moves a side slot by 3.7 cm per sample. Fed
straight into the controller that is speed jitter of ±0.1 m/s. Predicting
with the vehicle's own motion and blending in a share of each fix removes
most of it without lag for a vehicle that moves as modelled.
"""

import math
from dataclasses import dataclass

from agents.control.kinematics import DiffDrive, Limits, Pose, integrate_arc
from agents.control.reference import LeaderState
from agents.geo import wrap_angle

RESET_JUMP_M = 1.0  # a fix this far from the prediction is a new start, not noise


def _blend(predicted: Pose, measured: Pose, gain: float) -> Pose:
    return Pose(
        predicted.x + gain * (measured.x - predicted.x),
        predicted.y + gain * (measured.y - predicted.y),
        wrap_angle(predicted.theta + gain * wrap_angle(measured.theta - predicted.theta)),
    )


def _far(a: Pose, b: Pose) -> bool:
    return math.hypot(a.x - b.x, a.y - b.y) > RESET_JUMP_M or abs(
        wrap_angle(a.theta - b.theta)
    ) > math.radians(20.0)


@dataclass
class LeaderSmoother:
    # Share of each fix taken in. Speed and yaw rate pass unfiltered: they are
    # the feed-forward, and lag there costs more at turn exits than their
    # noise costs on the straights (measured in the paper-field scenario).
    gain: float = 0.2

    def __post_init__(self) -> None:
        self.state: LeaderState | None = None

    def reset(self) -> None:
        self.state = None

    def update(self, measured: LeaderState, dt: float) -> LeaderState:
        if self.state is None:
            self.state = measured
            return measured
        prev = self.state
        v, omega = measured.v, measured.omega
        predicted = integrate_arc(Pose(prev.x, prev.y, prev.theta), v, omega, dt)
        fix = Pose(measured.x, measured.y, measured.theta)
        pose = fix if _far(predicted, fix) else _blend(predicted, fix, self.gain)
        self.state = LeaderState(pose.x, pose.y, pose.theta, v, omega)
        return self.state


class RobotSmoother:
    """The robot's own pose: a copy of its kinematics, driven by the commands it was sent."""

    def __init__(self, limits: Limits, gain: float = 0.2) -> None:
        self.limits = limits
        self.gain = gain
        self.model: DiffDrive | None = None

    def reset(self) -> None:
        self.model = None

    def update(self, measured: Pose) -> Pose:
        """Correct the model's prediction with a fix; call `predict` after commanding."""
        if self.model is None or _far(self.model.pose, measured):
            speeds = (self.model.u, self.model.r) if self.model else (0.0, 0.0)
            self.model = DiffDrive(measured, self.limits)
            self.model.u, self.model.r = speeds
            return measured
        self.model.pose = _blend(self.model.pose, measured, self.gain)
        return self.model.pose

    def predict(self, u_cmd: float, r_cmd: float, dt: float) -> None:
        if self.model is not None:
            self.model.step(u_cmd, r_cmd, dt)
