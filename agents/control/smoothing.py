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
ROLLING_MPS = 0.5  # the yaw offset of a drive shows fully from this speed on
MIN_SPEED_SCALE, MAX_SPEED_SCALE = 0.7, 1.1
MAX_YAW_OFFSET_RPS = 0.05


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


class _GroundModel(DiffDrive):
    """The robot's kinematics with what the ground does to them: a share of the wheel
    speed lost to slip, and a yaw-rate offset (a drive that pulls to one side)."""

    speed_scale = 1.0
    yaw_offset_rps = 0.0

    def ground_motion(self, u_mps: float, r_rps: float) -> tuple[float, float]:
        rolling = min(1.0, abs(u_mps) / ROLLING_MPS)
        return self.speed_scale * u_mps, r_rps + self.yaw_offset_rps * rolling


class RobotSmoother:
    """The robot's own pose: a copy of its kinematics, driven by the commands it was sent.

    The copy also learns the robot's slip: the share of its wheel speed that
    becomes ground speed (`speed_scale`, from how far ahead of the fixes the
    copy runs) and a yaw-rate offset (`yaw_offset_rps`, from how the fixed
    heading turns away from the copy's). Without that, a robot that slips 5 %
    is seen a steady 2 cm ahead of where it is, and the controller, which
    feeds the same figures forward, lags its slot by 6 cm on the straights.
    """

    def __init__(
        self,
        limits: Limits,
        gain: float = 0.2,
        slip_gain: float = 0.01,
        yaw_offset_gain: float = 0.002,
    ) -> None:
        self.limits = limits
        self.gain = gain
        self.slip_gain = slip_gain
        self.yaw_offset_gain = yaw_offset_gain
        self.model: _GroundModel | None = None
        self.speed_scale = 1.0
        self.yaw_offset_rps = 0.0
        self._wheel_m = 0.0  # driven since the last fix, by the wheels
        self._since_s = 0.0

    def reset(self) -> None:
        """Forget the pose; what was learnt of the ground stays."""
        self.model = None

    def update(self, measured: Pose) -> Pose:
        """Correct the model's prediction with a fix; call `predict` after commanding."""
        if self.model is None or _far(self.model.pose, measured):
            speeds = (self.model.u, self.model.r) if self.model else (0.0, 0.0)
            self.model = _GroundModel(measured, self.limits)
            self.model.u, self.model.r = speeds
            self._learn_nothing()
            return measured
        self._learn(self.model.pose, measured)
        self.model.pose = _blend(self.model.pose, measured, self.gain)
        return self.model.pose

    def predict(self, u_cmd: float, r_cmd: float, dt: float) -> None:
        model = self.model
        if model is None:
            return
        model.speed_scale, model.yaw_offset_rps = self.speed_scale, self.yaw_offset_rps
        wheel_before = abs(model.u)
        model.step(u_cmd, r_cmd, dt)
        self._wheel_m += 0.5 * (wheel_before + abs(model.u)) * dt
        self._since_s += dt

    def wheel_command(self, u_mps: float, r_rps: float) -> tuple[float, float]:
        """The wheels' (u, r) that give this motion over the ground, by what was learnt."""
        rolling = min(1.0, abs(u_mps) / ROLLING_MPS)
        return u_mps / self.speed_scale, r_rps - self.yaw_offset_rps * rolling

    def _learn(self, predicted: Pose, measured: Pose) -> None:
        """Innovations in the robot's frame: along it from slip, in heading from the offset."""
        if self._wheel_m > 0.01:
            c, s = math.cos(predicted.theta), math.sin(predicted.theta)
            along_m = c * (measured.x - predicted.x) + s * (measured.y - predicted.y)
            scale = self.speed_scale + self.slip_gain * along_m / self._wheel_m
            self.speed_scale = min(max(scale, MIN_SPEED_SCALE), MAX_SPEED_SCALE)
        if self._since_s > 0.0 and self._wheel_m / self._since_s > ROLLING_MPS:
            turned = wrap_angle(measured.theta - predicted.theta) / self._since_s
            offset = self.yaw_offset_rps + self.yaw_offset_gain * turned
            self.yaw_offset_rps = min(max(offset, -MAX_YAW_OFFSET_RPS), MAX_YAW_OFFSET_RPS)
        self._learn_nothing()

    def _learn_nothing(self) -> None:
        self._wheel_m = 0.0
        self._since_s = 0.0
