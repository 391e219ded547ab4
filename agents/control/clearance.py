"""Keeping clear of the tractor when the plan cannot be trusted: after a link loss.

In a headland turn the default follower drives a copy of the tractor's turn,
shifted sideways, and crosses the part of the tractor's path the tractor has
not driven yet a few seconds before it gets there: safe while both move, a
trap if the robot halts there. So the follower looks a few seconds ahead,
with the tractor carried on at its speed and yaw rate (a U-turn ending when it
has turned round to its row) and the robot on a candidate command, and keeps
the distance between them at the same instants at least the protective
distance and a margin (`Clearance`):

- at a link timeout, halting is the rule, unless the tractor is predicted to
  drive into the halted robot: then it drives on, on the prediction, until a
  halt is safe (`halt_is_safe`);
- while rejoining its slot, the robot takes the first of these that keeps
  clear: the controller's command, the same more slowly, halting, backing
  away; if none does, the one that stays farthest from the tractor
  (`choose`). A command is judged turning for 2.5 s and then going straight
  on at the tractor's pace, and at that pace too once it has made up the
  slot error (the controller changes its command every tick, and drives to
  its slot, not past it); a halt for as long as it lasts.
  In a row, a command into the tractor's strip ahead of it counts as not
  clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.control.kinematics import Limits, Pose, integrate_arc
from agents.control.reference import LeaderState, to_body
from agents.geo import wrap_angle

XY = tuple[float, float]


@dataclass
class Clearance:
    # The protective stop's 3 m, and a margin for the prediction's error: 2 m for a halt
    # (the tractor is carried on blind for seconds), 1 m on the move with fresh poses.
    halt_clear_m: float = 5.0
    clear_m: float = 4.0
    horizon_s: float = 6.0
    # A command turns this long, then goes straight on: the controller changes it every
    # tick, and held for 6 s even a gentle curve would come round to the tractor.
    command_horizon_s: float = 2.5
    step_s: float = 0.25
    tie_m: float = 0.5  # none keeping clear, an alternative must beat the command by this
    nearing_m: float = 0.2  # a halted robot the tractor comes this much nearer is in its way
    strip_half_width_m: float = 3.0  # the tractor's strip, either side of its path
    strip_ahead_m: float = 30.0


def tractor_path(
    leader: LeaderState, turn_left_rad: float | None, settings: Clearance
) -> list[Pose]:
    """The tractor over the horizon, at its speed and yaw rate.

    `turn_left_rad`: how much more it turns in the headland turn it is in (it
    drives straight once turned round), or None outside a turn (then at most
    a U-turn's worth, so a circle never wraps back over the robot's row).
    """
    budget = math.pi if turn_left_rad is None else max(0.0, turn_left_rad)
    pose, turned, poses = Pose(leader.x, leader.y, leader.theta), 0.0, []
    for _ in range(round(settings.horizon_s / settings.step_s)):
        step_turn = leader.omega * settings.step_s
        if turned + abs(step_turn) > budget:
            step_turn = math.copysign(max(0.0, budget - turned), step_turn)
        turned += abs(step_turn)
        pose = integrate_arc(pose, leader.v, step_turn / settings.step_s, settings.step_s)
        poses.append(pose)
    return poses


def robot_path(
    robot: Pose,
    speed_mps: float,
    u_mps: float,
    r_rps: float,
    limits: Limits,
    settings: Clearance,
    turning_s: float | None = None,
    pace: tuple[float, float] | None = None,
) -> list[XY]:
    """The robot over the horizon from `speed_mps`, heading for (u, r) at its
    acceleration; after `turning_s` (if given) it drives straight on at u. With `pace`
    (the tractor's speed, the slot error), it is a follower driving to its slot: once it
    has gained the slot error on the tractor, or turned, it keeps the tractor's pace."""
    pose, v, points = Pose(robot.x, robot.y, robot.theta), speed_mps, []
    dt = settings.step_s
    curvature = r_rps / u_mps if abs(u_mps) > 1e-6 else 0.0
    gained_m = 0.0
    for k in range(round(settings.horizon_s / dt)):
        turned = turning_s is not None and k * dt >= turning_s
        bend = 0.0 if turned else curvature
        target = u_mps
        if pace is not None and u_mps > 0.0 and (turned or gained_m >= pace[1]):
            target = pace[0]
        change = max(-limits.max_accel_mps2 * dt, min(limits.max_accel_mps2 * dt, target - v))
        v_next = v + change
        mean_v = 0.5 * (v + v_next)
        pose = integrate_arc(pose, mean_v, mean_v * bend, dt)
        v = v_next
        if pace is not None:
            gained_m += (mean_v - pace[0]) * dt
        points.append((pose.x, pose.y))
    return points


def closest_m(robot: list[XY], tractor: list[Pose]) -> float:
    """The least distance between the two at the same instants."""
    return min(math.hypot(a[0] - b.x, a[1] - b.y) for a, b in zip(robot, tractor, strict=True))


def enters_strip_ahead(
    robot: list[XY], leader: LeaderState, tractor: list[Pose], settings: Clearance
) -> bool:
    """A point of the robot's path in the tractor's strip ahead of where the tractor is
    at that instant (in a row). Judged at the same instants, so a robot that follows in
    the tractor's tracks behind it (follow-me) is not "ahead"."""
    start_f, start_l = to_body(leader.x, leader.y, leader.theta, *robot[0])
    already_inside = 0.0 < start_f and abs(start_l) < settings.strip_half_width_m
    for (x, y), there in zip(robot, tractor, strict=True):
        forward, left = to_body(there.x, there.y, there.theta, x, y)
        inside = 0.0 < forward < settings.strip_ahead_m and abs(left) < settings.strip_half_width_m
        if inside and not already_inside:
            return True
    return False


@dataclass
class Candidate:
    u_mps: float
    r_rps: float
    closest_m: float
    ahead: bool


class ClearanceGuard:
    """The few-seconds look-ahead between the robot and the tractor."""

    def __init__(self, limits: Limits, settings: Clearance | None = None) -> None:
        self.limits = limits
        self.settings = settings or Clearance()

    def halt_is_safe(
        self, robot: Pose, speed_mps: float, leader: LeaderState, turn_left_rad: float | None
    ) -> bool:
        """Halting here keeps clear of the tractor: it stays the halt distance away, or it
        does not come nearer than it is now (a tractor standing, or driving away)."""
        tractor = tractor_path(leader, turn_left_rad, self.settings)
        stop = robot_path(robot, speed_mps, 0.0, 0.0, self.limits, self.settings)
        closest = closest_m(stop, tractor)
        now_m = math.hypot(robot.x - leader.x, robot.y - leader.y)
        return closest >= min(self.settings.halt_clear_m, now_m - self.settings.nearing_m)

    def choose(
        self,
        robot: Pose,
        speed_mps: float,
        command: tuple[float, float],
        leader: LeaderState,
        turn_left_rad: float | None,
        slot_error_m: float,
    ) -> tuple[float, float]:
        """The controller's command if it keeps clear, else the safest alternative."""
        s = self.settings
        tractor = tractor_path(leader, turn_left_rad, s)
        in_row = turn_left_rad is None
        u, r = command
        options = [(u, r), (0.5 * u, 0.5 * r), (0.0, 0.0), (self.limits.min_speed_mps, 0.0)]
        candidates = []
        for cu, cr in options:
            pace = (max(0.0, leader.v), slot_error_m)
            path = robot_path(robot, speed_mps, cu, cr, self.limits, s, s.command_horizon_s, pace)
            ahead = in_row and enters_strip_ahead(path, leader, tractor, s)
            candidates.append(Candidate(cu, cr, closest_m(path, tractor), ahead))
        for candidate in candidates:  # in order of preference: the first that keeps clear
            if candidate.closest_m >= s.clear_m and not candidate.ahead:
                return candidate.u_mps, candidate.r_rps
        best = max(candidates, key=lambda c: (not c.ahead, c.closest_m))
        first = candidates[0]
        if first.ahead == best.ahead and first.closest_m >= best.closest_m - s.tie_m:
            return u, r  # none keeps clear: the command, unless another is clearly better
        return best.u_mps, best.r_rps


def turn_left_rad(in_turn: bool, deviation_rad: float, omega_rps: float) -> float | None:
    """How much more a tractor in a headland turn will turn: to its row's heading reversed."""
    if not in_turn:
        return None
    turning_left = omega_rps >= 0.0
    done = deviation_rad if turning_left else -deviation_rad
    return max(0.0, math.pi - wrap_angle(done) if done > -0.5 else math.pi)
