"""The Follow leader task's driving, shared by the robot's runtime and the scenarios.

One tick: the leader's latest pose (farm grid, with its age), the robot's
pose, the farmer's mode and λ in; (u, r) out. In this order:

- **Prediction.** The pose is `age_s` old (latency, a lost datagram or
  two): it is carried forward to now with the leader's own speed and yaw
  rate (constant turn rate and speed), so the slot is where the tractor is
  now, not where it was.
- **Gaps.** Up to the link timeout the prediction bridges the gap, more
  carefully as it grows: past `grace_s` the robot's speed limit falls
  linearly to zero at the timeout.
- **Halt.** An older pose, or none: the robot halts and waits (the paper,
  section 4). The controller keeps what it knows of the field (which side of
  the tractor is unworked, the row, the turn it is in); only its view of the
  motion is forgotten. One exception, for safety: if the tractor, carried on
  blind, would drive into the halted robot (mid-turn, where the follower's
  copy of the turn crosses the tractor's path a few seconds ahead of it), the
  robot first drives on along the prediction until halting is safe
  (`clearing_way`, at most CLEAR_WAY_MAX_S).
- **Rejoin.** When poses return, the robot drives back to its slot, which is
  on the side it kept. Until it is there, `ClearanceGuard` lets it move only
  where it stays clear of the tractor: never into its strip ahead of it,
  never within the protective distance and a margin of where the tractor is
  going (agents/control/clearance.py).
- **Protective stop.** Within 3 m of the tractor the robot may only move away
  from it, whatever the controller says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agents.control.clearance import ClearanceGuard, turn_left_rad
from agents.control.follower import Follower, field_mode, make_follower
from agents.control.kinematics import Limits, Pose, integrate_arc
from agents.control.reference import LeaderState
from agents.control.slot import TurnDetector

MIN_SEPARATION_M = 3.0  # closer than this to the tractor, the follower only backs off
CLEAR_SEPARATION_M = 4.0
GAP_GRACE_S = 0.3  # a gap this short is bridged at full speed
# Of the speed limit, reached as the gap reaches the link timeout. Not lower: what the
# robot gives up in a gap it must make up after it (at 40 % an outage in a headland
# turn left it 4 m behind and 11.8 s to reconverge; at 85 % 8.9 s), and the prediction
# is still good at 1 s. The price: 0.7-1.4 m more coasting once it halts, blind; every
# command is still checked by ClearanceGuard, and the closest approach in the realistic
# scenario's 20 seeds stayed 3.7 m (docs/leader_follower.md, "Reconvergence").
CAREFUL_AT_TIMEOUT = 0.85
CLEAR_WAY_MAX_S = 8.0  # past the timeout, at most this long on the prediction out of the way
REJOINED_M = 0.3  # back in the slot: rejoin is over


@dataclass
class LeaderFix:
    """What the link knows of the leader: a measured state (farm grid) and its age."""

    state: LeaderState
    age_s: float
    in_field: bool = True


def predict(leader: LeaderState, age_s: float, turn_left: float | None = None) -> LeaderState:
    """The leader `age_s` later, at its own speed and yaw rate; in a headland turn
    (`turn_left`: how much more it turns) straight on once it has turned round."""
    if age_s <= 0.0:
        return leader
    start = Pose(leader.x, leader.y, leader.theta)
    turning_s = age_s
    if turn_left is not None and abs(leader.omega) > 1e-6:
        turning_s = min(age_s, turn_left / abs(leader.omega))
    pose = integrate_arc(start, leader.v, leader.omega, turning_s)
    pose = integrate_arc(pose, leader.v, 0.0, age_s - turning_s)
    omega = leader.omega if turning_s == age_s else 0.0
    return LeaderState(pose.x, pose.y, pose.theta, leader.v, omega)


def careful_speed_mps(age_s: float, limit_mps: float, timeout_s: float) -> float:
    """The speed limit while a gap is bridged: full up to GAP_GRACE_S, falling linearly
    to CAREFUL_AT_TIMEOUT of it at the timeout (then the robot halts)."""
    grace_s = min(GAP_GRACE_S, 0.5 * timeout_s)
    if age_s <= grace_s:
        return limit_mps
    share = min(1.0, (age_s - grace_s) / (timeout_s - grace_s))
    return limit_mps * (1.0 - (1.0 - CAREFUL_AT_TIMEOUT) * share)


@dataclass
class ProtectiveStop:
    """Within MIN_SEPARATION_M of the tractor the robot may only move away from it.

    It clears again only past CLEAR_SEPARATION_M, so it does not chatter at the edge.
    """

    min_m: float = MIN_SEPARATION_M
    clear_m: float = CLEAR_SEPARATION_M
    too_close: bool = False

    def limit(self, robot: Pose, leader_x: float, leader_y: float, u_mps: float) -> float:
        dx, dy = robot.x - leader_x, robot.y - leader_y
        distance = math.hypot(dx, dy)
        self.too_close = distance < (self.clear_m if self.too_close else self.min_m)
        if not self.too_close:
            return u_mps
        heading_away = dx * math.cos(robot.theta) + dy * math.sin(robot.theta)
        return u_mps if u_mps * heading_away > 0 else 0.0


def scale_to(u_mps: float, r_rps: float, limit_mps: float) -> tuple[float, float]:
    """Slow down to |u| <= limit on the same curve (r scaled with u)."""
    if abs(u_mps) <= limit_mps:
        return u_mps, r_rps
    scale = limit_mps / abs(u_mps)
    return u_mps * scale, r_rps * scale


@dataclass
class FollowLeader:
    """One Follow leader task: call `command` every control tick."""

    controller: str
    limits: Limits
    timeout_s: float = 1.0
    protective: ProtectiveStop = field(default_factory=ProtectiveStop)

    def __post_init__(self) -> None:
        self.follower: Follower = make_follower(self.controller, self.limits)
        self.guard = ClearanceGuard(self.limits)
        self.turns = TurnDetector()  # the tractor's turns, for the look-ahead
        self._turn_omega = 0.0  # the largest yaw rate of fresh poses in this turn
        self.waiting_for_leader = False  # no fresh pose: driving on the prediction, or halted
        self.halted = False
        self.clearing_way = False  # no fresh pose, but halting here would be in the tractor's way
        self.rejoining = False
        self.leader_now: LeaderState | None = None  # the prediction used last
        self.speed_mps = 0.0  # what the robot's speed will be by now, from what it was sent
        self._last_at: float | None = None
        self._follower_at: float | None = None
        self._u_sent = 0.0

    @property
    def too_close(self) -> bool:
        return self.protective.too_close

    def command(
        self,
        now: float,
        robot: Pose,
        fix: LeaderFix | None,
        mode: str,
        lambda_m: float,
        max_speed_mps: float | None = None,
    ) -> tuple[float, float]:
        """(u, r) for this tick; `max_speed_mps` is the farm's limit for this robot."""
        limit = min(max_speed_mps or self.limits.max_speed_mps, self.limits.max_speed_mps)
        self._follow_own_speed(now)
        fresh = fix is not None and fix.age_s <= self.timeout_s
        self.waiting_for_leader = not fresh
        if not fresh:
            return self._sent(*self._without_leader(now, robot, fix, mode, lambda_m, limit))
        assert fix is not None
        if self.halted or self.clearing_way:  # back from a halt, or from driving blind
            self.halted, self.clearing_way, self.rejoining = False, False, True
        leader = self._leader_now(now, fix)
        self.follower.catching_up = self.rejoining
        u, r = self._drive(now, robot, leader, fix, mode, lambda_m)
        u, r = scale_to(u, r, careful_speed_mps(fix.age_s, limit, self.timeout_s))
        if self.rejoining:
            if self.follower.slot_error_m < REJOINED_M:
                self.rejoining = False
            else:
                turn = self._turn_left()
                error_m = self.follower.slot_error_m
                u, r = self.guard.choose(robot, self.speed_mps, (u, r), leader, turn, error_m)
        return self._sent(self.protective.limit(robot, leader.x, leader.y, u), r)

    def _without_leader(
        self,
        now: float,
        robot: Pose,
        fix: LeaderFix | None,
        mode: str,
        lambda_m: float,
        limit: float,
    ) -> tuple[float, float]:
        """Halt, unless the tractor is predicted to drive into a halted robot: then drive
        on, on the prediction and at the slot's pace, until halting is safe."""
        if not self.halted and fix is not None and fix.age_s <= self.timeout_s + CLEAR_WAY_MAX_S:
            leader = self._leader_now(now, fix)
            if not self.guard.halt_is_safe(robot, self.speed_mps, leader, self._turn_left()):
                self.clearing_way = True
                u, r = scale_to(*self._drive(now, robot, leader, fix, mode, lambda_m), limit)
                return self.protective.limit(robot, leader.x, leader.y, u), r
        if not self.halted:
            self.halted, self.clearing_way = True, False
            self.follower.link_lost()
        return 0.0, 0.0

    def _leader_now(self, now: float, fix: LeaderFix) -> LeaderState:
        state, turn_left = self._turning_on(fix), None
        if self.turns.in_turn:
            turn_left = turn_left_rad(True, self.turns.deviation_rad, state.omega)
        leader = predict(state, fix.age_s, turn_left)
        dt = 0.0 if self._follower_at is None else now - self._follower_at
        self.turns.update(leader, dt)
        self.leader_now = leader
        return leader

    def _drive(
        self,
        now: float,
        robot: Pose,
        leader: LeaderState,
        fix: LeaderFix,
        mode: str,
        lambda_m: float,
    ) -> tuple[float, float]:
        dt = 0.0 if self._follower_at is None else now - self._follower_at
        self._follower_at = now
        return self.follower.command(robot, leader, field_mode(mode, fix.in_field), lambda_m, dt)

    def _turning_on(self, fix: LeaderFix) -> LeaderState:
        """The state to carry forward. A U-turn is two quarter-turns with a short straight
        between them: a pose from that straight, carried on blind through an outage, drove
        the robot straight on while the tractor turned on (45 degrees off its heading when
        the link came back). So an old pose in a turn keeps the turn's yaw rate."""
        state = fix.state
        if not self.turns.in_turn:
            self._turn_omega = 0.0
        elif fix.age_s <= GAP_GRACE_S:
            if abs(state.omega) > abs(self._turn_omega):
                self._turn_omega = state.omega
        elif abs(state.omega) < 0.5 * abs(self._turn_omega):
            return LeaderState(state.x, state.y, state.theta, state.v, self._turn_omega)
        return state

    def _turn_left(self) -> float | None:
        leader = self.leader_now
        omega = leader.omega if leader is not None else 0.0
        return turn_left_rad(self.turns.in_turn, self.turns.deviation_rad, omega)

    def _follow_own_speed(self, now: float) -> None:
        """The robot's speed by now, from its last command (the drive's lag and acceleration)."""
        dt = 0.0 if self._last_at is None else max(0.0, now - self._last_at)
        self._last_at = now
        gain = 1.0 - math.exp(-dt / self.limits.lag_s) if self.limits.lag_s > 0 else 1.0
        step = self.limits.max_accel_mps2 * dt
        change = (self._u_sent - self.speed_mps) * gain
        self.speed_mps += max(-step, min(step, change))

    def _sent(self, u_mps: float, r_rps: float) -> tuple[float, float]:
        self._u_sent = u_mps
        return u_mps, r_rps
