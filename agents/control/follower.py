"""Leader-follower controllers: the paper's law and the default slot tracker.

The runtime calls, at its control rate:

    follower = make_follower("default", limits)
    u, r = follower.command(robot_pose, leader_state, mode, lambda_m, dt)

`mode` is 'back', 'left' or 'right'. For follow-me on the road pass 'back'
and the field mode once the leader is in the field (see `field_mode`): the
default follower blends from one slot to the other by itself.
"""

import math
from dataclasses import dataclass, field
from typing import Protocol

from agents.control.kinematics import Limits, Pose, clamp
from agents.control.reference import LeaderState, RefPose, reference_point, reference_pose, to_body
from agents.control.slot import SlotPlanner
from agents.control.smoothing import LeaderSmoother, RobotSmoother
from agents.geo import wrap_angle

CATCH_UP_M = 1.0  # this far behind its slot, a rejoining robot turns without braking


def field_mode(mode: str, leader_in_field: bool) -> str:
    """Follow-me ('back') on the road, the farmer's mode in the field."""
    return mode if leader_in_field else "back"


class Follower(Protocol):
    saturated: bool
    slot_error_m: float
    # Rejoining after a link loss, metres behind: hurry rather than keep the curve.
    catching_up: bool

    def command(
        self, robot: Pose, leader: LeaderState, mode: str, lambda_m: float, dt: float
    ) -> tuple[float, float]: ...

    def reset(self) -> None:
        """A new task: forget everything."""
        ...

    def link_lost(self) -> None:
        """The leader's stream stopped and the robot halts: forget the motion (the
        leader will have moved on), keep what is known of the field (its side, the
        row, the turn)."""
        ...

    def slot_pose(self, leader: LeaderState) -> RefPose:
        """The slot this follower is tracking, applied to a given leader state."""
        ...

    @property
    def slot_speed_mps(self) -> float:
        """How fast the slot moves now (what the robot needs to keep it)."""
        ...


def saturate(
    u_mps: float, r_rps: float, limits: Limits, keep_speed: bool = False
) -> tuple[float, float, bool]:
    """Scale (u, r) together into the limits, keeping the curvature r/u.

    Clamping each on its own would change the path the robot drives: at the
    speed limit in a curve it would keep turning at full rate on a wider
    circle; scaled, it drives the same curve, only slower. With `keep_speed`
    (catching up metres behind, after a link loss) the yaw limit clamps the
    yaw rate alone: the heading comes round just as fast at the limit, and
    turning on the spot would give away the ground the robot has to make up.
    """
    scale = 1.0
    if u_mps > limits.max_speed_mps:
        scale = limits.max_speed_mps / u_mps
    elif u_mps < limits.min_speed_mps:
        scale = limits.min_speed_mps / u_mps
    if abs(r_rps) * scale > limits.max_yaw_rate_rps:
        if keep_speed:
            r_limit = math.copysign(limits.max_yaw_rate_rps, r_rps)
            return u_mps * scale, r_limit, True
        scale = limits.max_yaw_rate_rps / abs(r_rps)
    return u_mps * scale, r_rps * scale, scale < 0.999


# --- the paper's law ------------------------------------------------------------


@dataclass
class PaperGains:
    """Table 2 of the paper."""

    k_pu: float = 0.3
    k_pr: float = 0.6
    k_ir: float = 1.0
    k_dr: float = 2.2
    derivative_tau_s: float = 0.2  # low-pass on dα/dt, so noise is not amplified 2.2 times
    integral_limit_rad_s: float = 0.6  # k_ir·∫α can never ask for more than the yaw limit
    alpha_deadband_m: float = 0.2  # closer than this, the bearing to T_ref is noise


class PaperFollower:
    """Equation (5): u = k_pu·d, r = PID on the bearing α to T_ref (equation 3).

    On a straight at constant leader speed v it settles where k_pu·d = v,
    that is v/k_pu behind its point (5.6 m at 6 km/h): a proportional law
    has no other way to ask for speed.
    """

    def __init__(self, limits: Limits, gains: PaperGains | None = None) -> None:
        self.limits = limits
        self.gains = gains or PaperGains()
        self.reset()

    def reset(self) -> None:
        self.saturated = False
        self.slot_error_m = 0.0
        self.catching_up = False  # nothing to change: equation (5) clamps u and r each alone
        self._integral = 0.0
        self._alpha_prev: float | None = None
        self._alpha_rate = 0.0
        self._mode, self._lambda_m = "right", 0.0
        self._leader = LeaderState(0.0, 0.0, 0.0)

    def link_lost(self) -> None:
        # Equation (5) keeps no field knowledge: its slot is always on the same side.
        self._integral = 0.0
        self._alpha_prev = None
        self._alpha_rate = 0.0
        self.saturated = False

    def slot_pose(self, leader: LeaderState) -> RefPose:
        return reference_pose(leader, self._mode, self._lambda_m)

    @property
    def slot_speed_mps(self) -> float:
        return self.slot_pose(self._leader).speed_mps

    def command(
        self, robot: Pose, leader: LeaderState, mode: str, lambda_m: float, dt: float
    ) -> tuple[float, float]:
        self._mode, self._lambda_m, self._leader = mode, lambda_m, leader
        tx, ty = reference_point(leader, mode, lambda_m)
        distance_m = math.hypot(tx - robot.x, ty - robot.y)
        self.slot_error_m = distance_m
        alpha = self._bearing(robot, tx, ty, distance_m)
        u_mps = clamp(self.gains.k_pu * distance_m, 0.0, self.limits.max_speed_mps)
        r_rps = self._pid(alpha, dt)
        r_limit = self.limits.max_yaw_rate_rps
        self.saturated = u_mps >= self.limits.max_speed_mps or abs(r_rps) >= r_limit
        return u_mps, clamp(r_rps, -r_limit, r_limit)

    def _bearing(self, robot: Pose, tx: float, ty: float, distance_m: float) -> float:
        if distance_m < self.gains.alpha_deadband_m:
            return 0.0
        return wrap_angle(math.atan2(ty - robot.y, tx - robot.x) - robot.theta)

    def _pid(self, alpha: float, dt: float) -> float:
        g = self.gains
        if self._alpha_prev is not None and dt > 0.0:
            raw_rate = wrap_angle(alpha - self._alpha_prev) / dt  # wrapped: no 2π spikes
            self._alpha_rate += (raw_rate - self._alpha_rate) * min(1.0, dt / g.derivative_tau_s)
        self._alpha_prev = alpha
        r_unsat = g.k_pr * alpha + g.k_ir * self._integral + g.k_dr * self._alpha_rate
        pushing_further = abs(r_unsat) >= self.limits.max_yaw_rate_rps and r_unsat * alpha > 0
        if not pushing_further:  # anti-windup: stop integrating into the limit
            limit = g.integral_limit_rad_s / g.k_ir
            self._integral = clamp(self._integral + alpha * dt, -limit, limit)
        return g.k_pr * alpha + g.k_ir * self._integral + g.k_dr * self._alpha_rate


# --- the default: slot-pose tracking with feed-forward --------------------------


@dataclass
class SlotGains:
    """Kanayama-type tracking law, scheduled on the slot's own speed.

    The lateral gain acts per metre driven (k_y·v), and the damping terms
    scale with sqrt(ω² + k_y·v²): the same path-wise behaviour at 1 or 3 m/s,
    so nothing is re-tuned per speed.
    """

    k_y_per_m2: float = 0.5
    damping: float = 0.85
    min_bandwidth_rps: float = 0.6  # keeps along-track correction when the leader stops
    max_bandwidth_rps: float = 1.6  # above this the 0.25 s actuator lag makes it ring
    closing_brake_share: float = 0.6  # of the acceleration limit, for braking into the slot


@dataclass
class SlotFollower:
    """Track the slot pose and feed forward the slot's own velocity."""

    limits: Limits
    gains: SlotGains = field(default_factory=SlotGains)
    keep_field_side: bool = True
    plan_turns: bool = True  # off: equation (3) through turns too (for comparison only)
    smooth: bool = True  # observers on both vehicles' fixes

    def __post_init__(self) -> None:
        self.planner = SlotPlanner(keep_field_side=self.keep_field_side, plan_turns=self.plan_turns)
        self._leader_filter = LeaderSmoother()
        self._robot_filter = RobotSmoother(self.limits)
        self.reset()

    def reset(self) -> None:
        self.planner.reset()
        self._leader_filter.reset()
        self._robot_filter.reset()
        self.saturated = False
        self.slot_error_m = 0.0
        self.reference: RefPose | None = None
        self.catching_up = False  # set by FollowLeader while rejoining after a link loss

    def link_lost(self) -> None:
        # The planner keeps the side, the row and the turn: a reset here once sent the
        # robot across behind the tractor to the worked side for the rest of the field.
        self._leader_filter.reset()
        self._robot_filter.reset()
        self.saturated = False

    def slot_pose(self, leader: LeaderState) -> RefPose:
        return self.planner.slot_pose(leader)

    @property
    def slot_speed_mps(self) -> float:
        return self.reference.speed_mps if self.reference else 0.0

    @property
    def effective_mode(self) -> str:
        """The side the slot is on now ('right' reads 'left' on the way back)."""
        return self.planner.effective_mode

    def command(
        self, robot: Pose, leader: LeaderState, mode: str, lambda_m: float, dt: float
    ) -> tuple[float, float]:
        if self.smooth:
            leader = self._leader_filter.update(leader, dt)
            robot = self._robot_filter.update(robot)
        margin_mps = self.limits.max_speed_mps - abs(leader.v)
        ref = self.planner.reference(leader, mode, lambda_m, dt, margin_mps)
        self.reference = ref
        self.slot_error_m = math.hypot(ref.x - robot.x, ref.y - robot.y)
        u_mps, r_rps = self._track(robot, ref)
        if self.smooth:  # ask the wheels for what the ground will make of it
            u_mps, r_rps = self._robot_filter.wheel_command(u_mps, r_rps)
        slot_ahead_m = to_body(robot.x, robot.y, robot.theta, ref.x, ref.y)[0]
        keep_speed = self.catching_up and slot_ahead_m > CATCH_UP_M
        u_mps, r_rps, self.saturated = saturate(u_mps, r_rps, self.limits, keep_speed)
        if self.smooth:
            self._robot_filter.predict(u_mps, r_rps, dt)
        return u_mps, r_rps

    def _track(self, robot: Pose, ref: RefPose) -> tuple[float, float]:
        g = self.gains
        e_x, e_y = to_body(robot.x, robot.y, robot.theta, ref.x, ref.y)
        e_theta = wrap_angle(ref.theta - robot.theta)
        v_ref = ref.speed_along_mps
        bandwidth = math.sqrt(ref.omega**2 + g.k_y_per_m2 * v_ref**2)
        bandwidth = clamp(bandwidth, g.min_bandwidth_rps, g.max_bandwidth_rps)
        k_x = k_theta = 2.0 * g.damping * bandwidth
        sinc = 1.0 if abs(e_theta) < 1e-6 else math.sin(e_theta) / e_theta
        u_mps = v_ref * math.cos(e_theta) + self._closing_mps(k_x, e_x)
        r_rps = ref.omega + g.k_y_per_m2 * v_ref * sinc * e_y + k_theta * e_theta
        return u_mps, r_rps

    def _closing_mps(self, k_x: float, e_x: float) -> float:
        """How much faster (or slower) than the slot: k_x·e_x near it, but never faster
        than the robot can brake off again by the time it arrives. Far behind (after a
        link loss) a proportional law arrives at full speed and overshoots."""
        brake = self.gains.closing_brake_share * self.limits.max_accel_mps2
        return math.copysign(min(k_x * abs(e_x), math.sqrt(2.0 * brake * abs(e_x))), e_x)


def make_follower(name: str, limits: Limits) -> Follower:
    """'default' (slot tracking) or 'paper' (equation 5 with Table 2's gains)."""
    if name == "default":
        return SlotFollower(limits)
    if name == "paper":
        return PaperFollower(limits)
    raise ValueError(f"unknown follower controller {name!r}; expected 'default' or 'paper'")
