"""A straight or circling leader and a loop that runs one follower against it."""

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from agents.control.follower import Follower
from agents.control.kinematics import DiffDrive, Limits, Pose, integrate_arc
from agents.control.reference import LeaderState, reference_pose

DT = 0.1


@dataclass
class Run:
    t: list[float] = field(default_factory=list)
    u_cmd: list[float] = field(default_factory=list)
    slot_error_m: list[float] = field(default_factory=list)
    separation_m: list[float] = field(default_factory=list)
    robot: list[Pose] = field(default_factory=list)


def run_follower(
    follower: Follower,
    leader_motion: Callable[[float], tuple[float, float]],
    mode_at: Callable[[float], str],
    seconds: float,
    lambda_m: float = 7.0,
    limits: Limits | None = None,
    start_mode: str | None = None,
) -> Run:
    """leader_motion(t) -> (v, omega); the robot starts at rest in its slot."""
    leader = Pose(0.0, 0.0, 0.0)
    first = reference_pose(LeaderState(0.0, 0.0, 0.0), start_mode or mode_at(0.0), lambda_m)
    robot = DiffDrive(Pose(first.x, first.y, first.theta), limits or Limits())
    run, t = Run(), 0.0
    v, omega = leader_motion(0.0)
    while t < seconds:
        state = LeaderState(leader.x, leader.y, leader.theta, v, omega)
        u, r = follower.command(robot.pose, state, mode_at(t), lambda_m, DT)
        slot = follower.slot_pose(state)
        run.t.append(t)
        run.u_cmd.append(u)
        run.slot_error_m.append(math.hypot(slot.x - robot.pose.x, slot.y - robot.pose.y))
        run.separation_m.append(math.hypot(leader.x - robot.pose.x, leader.y - robot.pose.y))
        run.robot.append(robot.pose)
        robot.step(u, r, DT)
        v, omega = leader_motion(t)
        leader = integrate_arc(leader, v, omega, DT)
        t += DT
    return run


def after(run: Run, t0: float, values: list[float]) -> list[float]:
    return [v for t, v in zip(run.t, values, strict=True) if t >= t0]
