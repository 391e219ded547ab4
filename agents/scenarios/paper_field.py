"""The paper's field test in simulation: one tractor, one robot in right mode, λ = 7 m.

Rows at about 6 km/h, headland U-turns where the driver speeds up to
2.2 m/s, RTK-like noise on both vehicles, the robot's speed limit. The same
drive and the same noise are replayed for every controller.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from agents.control.advice import FollowerReport, driver_advice
from agents.control.drive_script import FieldLayout, ScriptedDriver, field_drive
from agents.control.follower import Follower, SlotFollower, make_follower
from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.metrics import (
    RECONVERGED_HOLD_S,
    RECONVERGED_M,
    SETTLE_WINDOW_S,
    rms,
    rounded,
)
from agents.control.reference import LeaderState, reference_pose
from agents.geo import wrap_angle
from agents.scenarios.sim import CONTROL_DT_S, Noise, farm_origin

CONTROLLERS = ("paper", "default")
# Not a controller the runtime offers: the default law with equation (3)'s slot
# kept through the turns, to show what the turn plan does on its own.
ABLATION = "default-eq3-turns"
MODE = "right"
LAMBDA_M = 7.0


@dataclass
class Settings:
    robot_max_speed_mps: float = 2.0
    rows: int = 5  # four headland turns: right, left, right, left
    row_length_m: float = 90.0
    turn_radius_m: float = 6.0
    seed: int = 7
    noise: Noise = field(default_factory=Noise)

    @property
    def limits(self) -> Limits:
        return Limits(max_speed_mps=self.robot_max_speed_mps)

    def layout(self) -> FieldLayout:
        x0, y0 = farm_origin()
        # Two working widths per pass: the tractor's strip and the robot's.
        return FieldLayout(
            x0,
            y0,
            math.pi / 2,
            self.row_length_m,
            self.rows,
            2 * LAMBDA_M,
            advance="right",
            turn_radius_m=self.turn_radius_m,
        )


@dataclass
class Trace:
    """One controller's run, sampled every control step (true values)."""

    t: list[float] = field(default_factory=list)
    tractor: list[tuple[float, float, float]] = field(default_factory=list)
    robot: list[tuple[float, float, float]] = field(default_factory=list)
    slot: list[tuple[float, float]] = field(default_factory=list)
    slot_error_m: list[float] = field(default_factory=list)
    heading_error_rad: list[float] = field(default_factory=list)
    tractor_speed_mps: list[float] = field(default_factory=list)
    robot_speed_mps: list[float] = field(default_factory=list)
    saturated: list[bool] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)  # 'row' or 'turn'
    advice_kmh: list[float | None] = field(default_factory=list)  # what the cab page would say


def start_robot(layout: FieldLayout, limits: Limits) -> DiffDrive:
    """At rest in its slot, as the paper's robot was when the driver set off."""
    tractor = layout.start_pose
    ref = reference_pose(LeaderState(tractor.x, tractor.y, tractor.theta), MODE, LAMBDA_M)
    return DiffDrive(Pose(ref.x, ref.y, ref.theta), limits)


def run_controller(name: str, settings: Settings) -> tuple[Trace, float]:
    """Drive the whole script with one controller; (trace, wall seconds)."""
    wall_start = time.perf_counter()
    layout = settings.layout()
    driver = ScriptedDriver(field_drive(layout), layout.start_pose)
    robot = start_robot(layout, settings.limits)
    follower = (
        SlotFollower(settings.limits, plan_turns=False)
        if name == ABLATION
        else make_follower(name, settings.limits)
    )
    rng = np.random.default_rng(settings.seed)
    trace = Trace()
    t = 0.0
    while not driver.done and t < 3600.0:
        leader_true = driver.state
        leader_seen = settings.noise.leader(rng, leader_true)
        robot_seen = settings.noise.robot(rng, robot.pose)
        u, r = follower.command(robot_seen, leader_seen, MODE, LAMBDA_M, CONTROL_DT_S)
        record(trace, t, driver, leader_true, robot, follower)
        trace.advice_kmh.append(advise(follower, leader_seen, settings.limits))
        driver.step(CONTROL_DT_S)
        robot.step(u, r, CONTROL_DT_S)
        t += CONTROL_DT_S
    return trace, time.perf_counter() - wall_start


def record(
    trace: Trace,
    t: float,
    driver: ScriptedDriver,
    leader: LeaderState,
    robot: DiffDrive,
    follower: Follower,
) -> None:
    slot = follower.slot_pose(leader)  # the slot it aims for, on the true tractor pose
    pose = robot.pose
    trace.t.append(t)
    trace.tractor.append((leader.x, leader.y, leader.theta))
    trace.robot.append((pose.x, pose.y, pose.theta))
    trace.slot.append((slot.x, slot.y))
    trace.slot_error_m.append(math.hypot(slot.x - pose.x, slot.y - pose.y))
    trace.heading_error_rad.append(wrap_angle(pose.theta - leader.theta))
    trace.tractor_speed_mps.append(leader.v)
    trace.robot_speed_mps.append(robot.u)
    trace.saturated.append(follower.saturated)
    trace.phase.append(driver.segment.kind)


def advise(follower: Follower, leader: LeaderState, limits: Limits) -> float | None:
    """The speed the cab page would advise for this follower's report (km/h), if any."""
    report = FollowerReport(
        "robot",
        follower.slot_error_m,
        follower.saturated,
        limits.max_speed_mps,
        follower.slot_speed_mps,
    )
    advice = driver_advice(leader.v, [report])
    return advice.target_speed_kmh if advice else None


def advice_episodes(trace: Trace, merge_gap_s: float = 2.0) -> list[dict[str, object]]:
    """Spells of advice (gaps under merge_gap_s bridged), each with the lowest speed advised."""
    episodes: list[dict[str, object]] = []
    lowest: dict[int, float] = {}
    last_i: int | None = None
    for i, kmh in enumerate(trace.advice_kmh):
        if kmh is None:
            continue
        if last_i is None or (i - last_i) * CONTROL_DT_S > merge_gap_s:
            episodes.append({"from_s": round(trace.t[i], 1)})
        key = len(episodes) - 1
        lowest[key] = min(lowest.get(key, kmh), kmh)
        episodes[-1]["to_s"] = round(trace.t[i] + CONTROL_DT_S, 1)
        last_i = i
    for key, episode in enumerate(episodes):
        episode["message"] = f"slow down to {lowest[key]:g} km/h"
    return episodes


def turn_ends(trace: Trace) -> list[int]:
    return [
        i
        for i in range(1, len(trace.t))
        if trace.phase[i - 1] == "turn" and trace.phase[i] == "row"
    ]


def straight_mask(trace: Trace) -> list[bool]:
    """In a row, and at least SETTLE_WINDOW_S after the start or the last turn."""
    mask, since_s = [], 0.0
    for i, phase in enumerate(trace.phase):
        since_s = 0.0 if phase == "turn" else since_s + (CONTROL_DT_S if i else 0.0)
        mask.append(phase == "row" and since_s >= SETTLE_WINDOW_S)
    return mask


def reconverge_s(trace: Trace, end: int) -> float | None:
    """Seconds from a turn's end until the slot error stays under 0.2 m for 2 s."""
    hold = round(RECONVERGED_HOLD_S / CONTROL_DT_S)
    for i in range(end, len(trace.t) - hold):
        if trace.phase[i] == "turn":
            return None  # the next turn came first
        if all(e < RECONVERGED_M for e in trace.slot_error_m[i : i + hold]):
            return trace.t[i] - trace.t[end]
    return None


def metrics(trace: Trace, wall_s: float) -> dict[str, float | None]:
    straight = straight_mask(trace)
    err_straight = [e for e, s in zip(trace.slot_error_m, straight, strict=True) if s]
    err_turn = [e for e, p in zip(trace.slot_error_m, trace.phase, strict=True) if p == "turn"]
    ends = [reconverge_s(trace, i) for i in turn_ends(trace)]
    distances = [
        math.hypot(tx - rx, ty - ry)
        for (tx, ty, _), (rx, ry, _) in zip(trace.tractor, trace.robot, strict=True)
    ]
    return {
        "rms_slot_error_straight_m": rounded(rms(err_straight), 4),
        "max_slot_error_straight_m": rounded(max(err_straight), 3),
        "max_slot_error_turn_m": rounded(max(err_turn), 3),
        "reconverge_s": None if None in ends else rounded(max(ends), 1),  # type: ignore[type-var]
        "mean_leader_distance_m": rounded(sum(distances) / len(distances), 2),
        "rms_heading_error_deg": rounded(math.degrees(rms(trace.heading_error_rad)), 2),
        "saturated_fraction": rounded(sum(trace.saturated) / len(trace.saturated), 3),
        "min_separation_m": rounded(min(distances), 2),
        "sim_s": rounded(trace.t[-1] + CONTROL_DT_S, 1),
        "wall_s": rounded(wall_s, 2),
    }


def run(
    settings: Settings | None = None, ablation: bool = False
) -> dict[str, tuple[Trace, dict[str, float | None]]]:
    """Every controller on the same drive with the same noise: {name: (trace, metrics)}."""
    settings = settings or Settings()
    results = {}
    for name in CONTROLLERS + ((ABLATION,) if ablation else ()):
        trace, wall_s = run_controller(name, settings)
        results[name] = (trace, metrics(trace, wall_s))
    return results
