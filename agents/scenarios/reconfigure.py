"""Two followers, one sent to charge mid-field: the other closes up at the next headland.

Tractor, A in slot ('right', 1) and B in ('right', 2), working width 7 m.
Half-way along the second row A leaves for the charging station (back along
its own, already worked strip, so it never crosses the others). The
formation reports the strip A left unworked, and at the next headland B is
given A's slot; the driver then shifts rows by two working widths, not three.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from agents.control.drive_script import FieldLayout, ScriptedDriver, field_drive
from agents.control.follower import SlotFollower
from agents.control.formation import Formation, FormationChange, Slot, UncoveredStrip
from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.metrics import rounded
from agents.control.pure_pursuit import PurePursuit
from agents.control.reference import LeaderState, reference_pose
from agents.geo import UtmFrame
from agents.scenarios.sim import (
    APELSVOLL_LAT,
    APELSVOLL_LON,
    CONTROL_DT_S,
    Noise,
    farm_origin,
)

WIDTH_M = 7.0
ROW_LENGTH_M = 100.0
LEAVE_ROW, LEAVE_AT_M = 1, 50.0  # half-way along the second row
REFILLED_M, REFILLED_HOLD_S = 0.2, 2.0


@dataclass
class Robot:
    name: str
    body: DiffDrive
    follower: SlotFollower
    leaving: PurePursuit | None = None
    errors: list[tuple[float, float]] = field(default_factory=list)  # (t, slot error)


@dataclass
class Outcome:
    leave_t: float | None = None
    headland_t: float | None = None
    change: FormationChange | None = None
    strip: UncoveredStrip | None = None
    charger_reached_t: float | None = None
    min_separation_m: float = math.inf
    closest_pair: str = ""


def layout() -> FieldLayout:
    x0, y0 = farm_origin()
    # Three widths per pass while A is there, two after it has gone.
    spacing = [3 * WIDTH_M, 3 * WIDTH_M, 2 * WIDTH_M]
    return FieldLayout(x0, y0, math.pi / 2, ROW_LENGTH_M, 4, spacing, advance="right")


def make_robot(name: str, slot: Slot, start: Pose, limits: Limits) -> Robot:
    ref = reference_pose(
        LeaderState(start.x, start.y, start.theta), slot.side, slot.index * WIDTH_M
    )
    return Robot(name, DiffDrive(Pose(ref.x, ref.y, ref.theta), limits), SlotFollower(limits))


def charging_route(robot: Pose, field_layout: FieldLayout) -> list[tuple[float, float]]:
    """Back along its own strip to the headland it came from, then out to the station."""
    top_y = field_layout.origin_y + ROW_LENGTH_M
    station = (field_layout.origin_x - 15.0, top_y + 15.0)
    return [(robot.x, robot.y), (robot.x, top_y + 10.0), (station[0], top_y + 10.0), station]


def run(limits: Limits | None = None, seed: int = 11) -> dict[str, object]:
    wall_start = time.perf_counter()
    limits = limits or Limits(max_speed_mps=2.0)
    field_layout = layout()
    driver = ScriptedDriver(field_drive(field_layout), field_layout.start_pose)
    slots = {"A": Slot("right", 1), "B": Slot("right", 2)}
    formation = Formation(WIDTH_M, dict(slots))
    robots = {n: make_robot(n, s, field_layout.start_pose, limits) for n, s in slots.items()}
    rng, noise, outcome, t = np.random.default_rng(seed), Noise(), Outcome(), 0.0
    while not driver.done:
        leader_true = driver.state
        leader_seen = noise.leader(rng, leader_true)
        change = formation.update(leader_seen, CONTROL_DT_S)
        if change is not None:
            outcome.headland_t, outcome.change = t, change
        maybe_leave(formation, robots["A"], driver, leader_seen, field_layout, outcome, t)
        for robot in robots.values():
            drive_robot(robot, formation, leader_seen, leader_true, noise, rng, t)
        if robots["A"].leaving is not None and robots["A"].leaving.done:
            outcome.charger_reached_t = outcome.charger_reached_t or t
        track_separation(outcome, leader_true, robots)
        driver.step(CONTROL_DT_S)
        t += CONTROL_DT_S
    return report(outcome, robots["B"], t, time.perf_counter() - wall_start)


def maybe_leave(
    formation: Formation,
    robot: Robot,
    driver: ScriptedDriver,
    leader: LeaderState,
    field_layout: FieldLayout,
    outcome: Outcome,
    t: float,
) -> None:
    if robot.leaving is not None or driver.segment.kind != "row":
        return
    if driver.segment.row_index != LEAVE_ROW or driver.s_in_segment_m < LEAVE_AT_M:
        return
    slot = robot.follower.slot_pose(leader)
    outcome.strip = formation.leave(robot.name, leader, (slot.x, slot.y))
    outcome.leave_t = t
    route = charging_route(robot.body.pose, field_layout)
    robot.leaving = PurePursuit(route, max_speed_mps=1.5, lookahead_m=3.0)


def drive_robot(
    robot: Robot,
    formation: Formation,
    leader_seen: LeaderState,
    leader_true: LeaderState,
    noise: Noise,
    rng: np.random.Generator,
    t: float,
) -> None:
    seen = noise.robot(rng, robot.body.pose)
    if robot.leaving is not None:
        u, r = robot.leaving.command(seen)
    else:
        mode, lambda_m = formation.command_for(robot.name)
        u, r = robot.follower.command(seen, leader_seen, mode, lambda_m, CONTROL_DT_S)
        slot = robot.follower.slot_pose(leader_true)
        pose = robot.body.pose
        robot.errors.append((t, math.hypot(slot.x - pose.x, slot.y - pose.y)))
    robot.body.step(u, r, CONTROL_DT_S)


def track_separation(outcome: Outcome, leader: LeaderState, robots: dict[str, Robot]) -> None:
    points = {"tractor": (leader.x, leader.y)}
    points.update({n: (r.body.pose.x, r.body.pose.y) for n, r in robots.items()})
    names = sorted(points)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            d = math.hypot(points[a][0] - points[b][0], points[a][1] - points[b][1])
            if d < outcome.min_separation_m:
                outcome.min_separation_m, outcome.closest_pair = d, f"{a}-{b}"


def refilled_t(robot: Robot, after_t: float) -> float | None:
    """When B first held its new slot within 0.2 m for 2 s, after the headland."""
    hold = round(REFILLED_HOLD_S / CONTROL_DT_S)
    errors = [(t, e) for t, e in robot.errors if t >= after_t]
    for i in range(len(errors) - hold):
        if all(e < REFILLED_M for _, e in errors[i : i + hold]):
            return errors[i][0]
    return None


def report(outcome: Outcome, refiller: Robot, sim_s: float, wall_s: float) -> dict[str, object]:
    refill = refilled_t(refiller, outcome.headland_t) if outcome.headland_t else None
    frame = UtmFrame.around(APELSVOLL_LAT, APELSVOLL_LON)
    return {
        "leave_t_s": rounded(outcome.leave_t, 1),
        "headland_reassign_t_s": rounded(outcome.headland_t, 1),
        "new_slots": outcome.change.slots if outcome.change else None,
        "slot_refilled_t_s": rounded(refill, 1),
        "refilled_after_reassign_s": rounded(
            refill - outcome.headland_t if refill and outcome.headland_t else None, 1
        ),
        "uncovered_strip": outcome.strip.event(frame) if outcome.strip else None,
        "charger_reached_t_s": rounded(outcome.charger_reached_t, 1),
        "min_separation_m": rounded(outcome.min_separation_m, 2),
        "closest_pair": outcome.closest_pair,
        "sim_s": rounded(sim_s, 1),
        "wall_s": rounded(wall_s, 2),
    }
