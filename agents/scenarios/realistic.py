"""The paper's field test on a real link, in a real field: `paper-field --link realistic`.

The same drive as `paper_field` (five 90 m rows at 6 km/h, U-turns at
2.2 m/s, right mode, λ = 7 m), with what the ideal run leaves out:

- the m2m link: 0.1 s ± 0.03 s latency, 20 % of datagrams lost, one 3 s
  outage in a row and one during a headland turn, and the two vehicles'
  clocks off by up to half a second (and drifting 20 ppm);
- the robot: 5 % wheel slip, 10 % yaw slip and a 0.01 rad/s yaw bias;
- both receivers: besides the 2 cm white noise, a Gauss-Markov RTK drift of
  2 cm per axis (τ = 30 s) each, independent of each other;
- the driver: he wanders ±0.15 m off his line (τ = 15 s) and ±3 % in speed.

Everything on the robot side is the runtime's own code: the leader's
`PoseStreamer`, the follower's `LeaderLink` (clock offset, stale and future
poses) over `network.SimSocket`, the fixes turned into the grid by
`UtmFrame.theta_from_true` as the robot does, and `FollowLeader` (prediction,
gaps, halt, rejoin, protective stop) around the controller.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from agents.control.drive_script import ScriptedDriver, field_drive
from agents.control.follow_leader import FollowLeader, LeaderFix
from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.metrics import (
    RECONVERGED_HOLD_S,
    RECONVERGED_M,
    SETTLE_WINDOW_S,
    rms,
    rounded,
)
from agents.control.reference import LeaderState, reference_point, to_body
from agents.geo import UtmFrame
from agents.m2m import LeaderLink, PoseStreamer
from agents.scenarios import paper_field
from agents.scenarios.network import LinkModel, SimNetwork, SimSocket, gauss_markov_step
from agents.scenarios.sim import APELSVOLL_LAT, APELSVOLL_LON

STEP_S = 0.05  # the runtime's control tick
OUTAGE_S = 3.0
METRICS = (
    "rms_cross_track_straight_m",
    "rms_along_track_straight_m",
    "mean_along_track_straight_m",
    "max_slot_error_turn_m",
    "reconverge_s",
    "min_separation_m",
    "side_switches_after_outage",
    "closest_approach_during_rejoin_m",
)
LOWER_IS_WORSE = ("min_separation_m", "closest_approach_during_rejoin_m")
SIGNED = ("mean_along_track_straight_m",)  # the worst is the farthest from zero
LEADER_ADDRESS = ("10.0.0.1", 47001)
ROBOT_ADDRESS = ("10.0.0.2", 47002)


@dataclass
class World:
    """What the ideal scenario leaves out, besides the link."""

    wheel_slip: float = 0.05
    yaw_slip: float = 0.10
    yaw_bias_rps: float = 0.01
    drift_m: float = 0.02
    drift_tau_s: float = 30.0
    white_m: float = 0.02
    heading_sigma_rad: float = math.radians(0.3)
    speed_sigma_mps: float = 0.02
    yaw_rate_sigma_rps: float = 0.005
    wander_m: float = 0.15
    wander_tau_s: float = 15.0
    speed_wander: float = 0.03
    speed_wander_tau_s: float = 10.0
    clock_offset_s: float = 0.5  # at most, either way
    clock_drift_ppm: float = 20.0


@dataclass
class RealisticSettings:
    robot_max_speed_mps: float = 2.0
    seeds: int = 20
    latency_s: float = 0.1
    jitter_s: float = 0.03
    loss: float = 0.2
    outage_s: float = OUTAGE_S
    world: World = field(default_factory=World)
    field_settings: paper_field.Settings = field(default_factory=paper_field.Settings)

    @property
    def limits(self) -> Limits:
        return Limits(max_speed_mps=self.robot_max_speed_mps)


class SlippingRobot(DiffDrive):
    """The robot's wheels turn as commanded; the ground gives a little less, and a bias."""

    def __init__(self, pose: Pose, limits: Limits, world: World, bias_sign: float) -> None:
        super().__init__(pose, limits)
        self.world = world
        self.bias_rps = bias_sign * world.yaw_bias_rps

    def ground_motion(self, u_mps: float, r_rps: float) -> tuple[float, float]:
        w = self.world
        rolling = min(1.0, abs(u_mps) / 0.5)  # a bias of the drive, felt only while driving
        return (1.0 - w.wheel_slip) * u_mps, (1.0 - w.yaw_slip) * r_rps + self.bias_rps * rolling


class Receiver:
    """A GNSS receiver with white noise and a slow RTK drift, reporting TRUE headings."""

    def __init__(self, frame: UtmFrame, world: World, rng: np.random.Generator) -> None:
        self.frame, self.world, self.rng = frame, world, rng
        self.drift = [0.0, 0.0]

    def step(self, dt: float) -> None:
        w = self.world
        for axis in (0, 1):
            normal = float(self.rng.normal())
            self.drift[axis] = gauss_markov_step(
                self.drift[axis], dt, w.drift_m, w.drift_tau_s, normal
            )

    def fix(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """(lat, lon, true heading) of a vehicle at grid pose (x, y, theta)."""
        w, e = self.world, self.rng.normal(size=3)
        mx = x + self.drift[0] + w.white_m * float(e[0])
        my = y + self.drift[1] + w.white_m * float(e[1])
        lat, lon = self.frame.to_latlon(mx, my)
        heading = self.frame.true_from_theta(theta + w.heading_sigma_rad * float(e[2]), lat, lon)
        return lat, lon, heading


class DriverWander:
    """How far off his line and how much off his speed a human driver is, slowly varying."""

    def __init__(self, world: World, rng: np.random.Generator) -> None:
        self.world, self.rng = world, rng
        self.left_m = 0.0
        self.speed = 0.0

    def step(self, dt: float) -> tuple[float, float]:
        w, e = self.world, self.rng.normal(size=2)
        self.left_m = gauss_markov_step(self.left_m, dt, w.wander_m, w.wander_tau_s, float(e[0]))
        self.speed = gauss_markov_step(
            self.speed, dt, w.speed_wander, w.speed_wander_tau_s, float(e[1])
        )
        return self.left_m, 1.0 + self.speed


@dataclass
class Outage:
    start_s_m: float  # the driver's arc length at which it begins
    start_t: float | None = None


@dataclass
class RealisticTrace:
    t: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    row: list[int] = field(default_factory=list)
    tractor: list[tuple[float, float, float]] = field(default_factory=list)
    robot: list[tuple[float, float, float]] = field(default_factory=list)
    slot_error_m: list[float] = field(default_factory=list)
    expected_mode: list[str] = field(default_factory=list)
    outage: list[bool] = field(default_factory=list)
    waiting: list[bool] = field(default_factory=list)
    flags: list[str] = field(default_factory=list)  # for reading a run: halted, clearing, rejoining
    outages: list[tuple[float, float]] = field(default_factory=list)


def plan_outages(segments: list[Any], rng: np.random.Generator, rows: int) -> list[Outage]:
    """One outage in a row (an inner one, 25-60 % along), one in a headland turn."""
    starts, s_m = [], 0.0
    turns: list[tuple[float, float]] = []  # (start, length) of each whole U-turn
    for i, seg in enumerate(segments):
        starts.append(s_m)
        if seg.kind == "turn" and (i == 0 or segments[i - 1].kind != "turn"):
            turns.append((s_m, 0.0))
        if seg.kind == "turn":
            turns[-1] = (turns[-1][0], turns[-1][1] + seg.length_m)
        s_m += seg.length_m
    row_segments = [i for i, seg in enumerate(segments) if seg.kind == "row"][1 : rows - 1]
    row_i = int(rng.choice(row_segments))
    row_at = starts[row_i] + float(rng.uniform(0.25, 0.6)) * segments[row_i].length_m
    turn_start, turn_len = turns[int(rng.integers(len(turns)))]
    turn_at = turn_start + float(rng.uniform(0.0, 0.8)) * turn_len
    return sorted([Outage(row_at), Outage(turn_at)], key=lambda o: o.start_s_m)


def expected_mode(row_index: int, controller: str) -> str:
    """The side the controller keeps in this row: the default the unworked side
    (right going up, left coming back), the paper's law always right."""
    if controller == "paper" or row_index % 2 == 0:
        return paper_field.MODE
    return "left" if paper_field.MODE == "right" else "right"


def run_seed(controller: str, seed: int, settings: RealisticSettings) -> RealisticTrace:
    rngs = [np.random.default_rng([seed, k]) for k in range(8)]
    world = settings.world
    frame = UtmFrame.around(APELSVOLL_LAT, APELSVOLL_LON)
    layout = settings.field_settings.layout()
    segments = field_drive(layout)
    driver = ScriptedDriver(segments, layout.start_pose)
    start = paper_field.start_robot(layout, settings.limits).pose
    robot = SlippingRobot(start, settings.limits, world, 1.0 if rngs[0].random() < 0.5 else -1.0)
    link_model = LinkModel(settings.latency_s, settings.jitter_s, loss=settings.loss)
    network = SimNetwork(link_model, rngs[1])
    offsets = rngs[0].uniform(-world.clock_offset_s, world.clock_offset_s, size=2)
    drifts = rngs[0].uniform(-world.clock_drift_ppm, world.clock_drift_ppm, size=2)
    leader_sock = SimSocket("Arvaker", network, LEADER_ADDRESS, offsets[0], drifts[0])
    robot_sock = SimSocket("Alsvinn", network, ROBOT_ADDRESS, offsets[1], drifts[1])
    streamer = PoseStreamer(leader_sock)
    link = LeaderLink(robot_sock, LEADER_ADDRESS)
    follow = FollowLeader(controller, settings.limits)
    tractor_gnss, robot_gnss = Receiver(frame, world, rngs[2]), Receiver(frame, world, rngs[3])
    wander = DriverWander(world, rngs[4])
    outages = plan_outages(segments, rngs[5], layout.rows)
    trace = RealisticTrace()
    t = 0.0
    while not driver.done and t < 3600.0:
        network.now = t
        _start_outages(outages, driver, t, settings.outage_s, link_model, trace)
        tractor_gnss.step(STEP_S)
        robot_gnss.step(STEP_S)
        for message in leader_sock.poll():
            streamer.handle(message, t)
        streamer.tick(t, _leader_pose(driver, tractor_gnss, world, rngs[6]), step_s=STEP_S)
        link.tick(t)
        for message in robot_sock.poll():
            link.handle(message, t)
        seen = _robot_pose(robot.pose, robot_gnss, frame)
        u, r = follow.command(
            t, seen, _leader_fix(link, frame, t), paper_field.MODE, paper_field.LAMBDA_M
        )
        _record(trace, t, driver, robot, follow, controller, link_model)
        driver.wander_left_m, driver.speed_scale = wander.step(STEP_S)
        driver.step(STEP_S)
        robot.step(u, r, STEP_S)
        t += STEP_S
    return trace


def _start_outages(
    outages: list[Outage],
    driver: ScriptedDriver,
    t: float,
    outage_s: float,
    link_model: LinkModel,
    trace: RealisticTrace,
) -> None:
    for outage in outages:
        if outage.start_t is None and driver.s_m >= outage.start_s_m:
            outage.start_t = t
            link_model.outages.append((t, t + outage_s))
            trace.outages.append((t, t + outage_s))


def _leader_pose(
    driver: ScriptedDriver, gnss: Receiver, world: World, rng: np.random.Generator
) -> dict[str, Any]:
    """What the tractor's agent streams: its receiver's fix (true heading), speed, yaw rate."""
    state = driver.state
    lat, lon, heading = gnss.fix(state.x, state.y, state.theta)
    e = rng.normal(size=2)
    return {
        "lat": round(lat, 8),
        "lon": round(lon, 8),
        "heading": round(heading, 2),
        "speed": round(state.v + world.speed_sigma_mps * float(e[0]), 3),
        "yaw_rate": round(state.omega + world.yaw_rate_sigma_rps * float(e[1]), 4),
        "in_field": True,
    }


def _robot_pose(truth: Pose, gnss: Receiver, frame: UtmFrame) -> Pose:
    """The robot's own fix, into the grid as agents.behaviours.robot does it."""
    lat, lon, heading = gnss.fix(truth.x, truth.y, truth.theta)
    x, y = frame.to_xy(lat, lon)
    return Pose(x, y, frame.theta_from_true(heading, lat, lon))


def _leader_fix(link: LeaderLink, frame: UtmFrame, now: float) -> LeaderFix | None:
    pose = link.latest
    if pose is None:
        return None
    x, y = frame.to_xy(pose.lat, pose.lon)
    theta = frame.theta_from_true(pose.heading_deg, pose.lat, pose.lon)
    state = LeaderState(x, y, theta, pose.speed_mps, pose.yaw_rate_rps)
    return LeaderFix(state, link.age_s(now), pose.in_field)


def _record(
    trace: RealisticTrace,
    t: float,
    driver: ScriptedDriver,
    robot: DiffDrive,
    follow: FollowLeader,
    controller: str,
    link_model: LinkModel,
) -> None:
    leader, pose = driver.state, robot.pose
    trace.t.append(t)
    trace.phase.append(driver.segment.kind)
    trace.row.append(driver.segment.row_index + (1 if driver.segment.kind == "turn" else 0))
    trace.tractor.append((leader.x, leader.y, leader.theta))
    trace.robot.append((pose.x, pose.y, pose.theta))
    try:
        slot = follow.follower.slot_pose(leader)
        trace.slot_error_m.append(math.hypot(slot.x - pose.x, slot.y - pose.y))
    except AssertionError:  # no slot planned yet: the first tick
        trace.slot_error_m.append(0.0)
    trace.expected_mode.append(expected_mode(trace.row[-1], controller))
    trace.outage.append(link_model.in_outage(t))
    trace.waiting.append(follow.waiting_for_leader)
    trace.flags.append(
        ("H" if follow.halted else "")
        + ("C" if follow.clearing_way else "")
        + ("R" if follow.rejoining else "")
        + ("P" if follow.too_close else "")
    )


# --- figures -----------------------------------------------------------------------


def _eq3_errors(trace: RealisticTrace) -> tuple[np.ndarray, np.ndarray]:
    """(along, cross) of robot minus equation (3) on the side the controller keeps."""
    along, cross = [], []
    for (tx, ty, th), (rx, ry, _), mode in zip(
        trace.tractor, trace.robot, trace.expected_mode, strict=True
    ):
        px, py = reference_point(LeaderState(tx, ty, th), mode, paper_field.LAMBDA_M)
        a, c = to_body(px, py, th, rx, ry)
        along.append(a)
        cross.append(c)
    return np.array(along), np.array(cross)


def _settled_rows(trace: RealisticTrace) -> np.ndarray:
    """In a row, out of any outage, and SETTLE_WINDOW_S after the start, a turn or an outage."""
    t = np.array(trace.t)
    mask = np.zeros(len(t), dtype=bool)
    since = 0.0
    ends = {round(end / STEP_S) for _, end in trace.outages}
    for i, phase in enumerate(trace.phase):
        disturbed = phase == "turn" or trace.outage[i] or round(t[i] / STEP_S) in ends
        since = 0.0 if disturbed else since + (STEP_S if i else 0.0)
        mask[i] = phase == "row" and not trace.outage[i] and since >= SETTLE_WINDOW_S
    return mask


def _reconverged_after(trace: RealisticTrace, i0: int) -> float | None:
    """Seconds from index i0 until the slot error stays under 0.2 m for 2 s (None: never)."""
    hold = round(RECONVERGED_HOLD_S / STEP_S)
    errors = trace.slot_error_m
    for i in range(i0, len(errors) - hold):
        if all(e < RECONVERGED_M for e in errors[i : i + hold]):
            return trace.t[i] - trace.t[i0]
    return None


def _index(trace: RealisticTrace, t: float) -> int:
    return min(len(trace.t) - 1, max(0, round(t / STEP_S)))


def _after_turn_end(trace: RealisticTrace, i: int) -> int:
    """i itself in a row, else the first row sample after the turn i is in."""
    while i < len(trace.phase) - 1 and trace.phase[i] == "turn":
        i += 1
    return i


def _recoveries(trace: RealisticTrace) -> list[tuple[str, int, float | None]]:
    """(what, from index, seconds to reconverge) after every turn and every outage.

    An outage that ends in a turn is judged from the turn's end; a turn that
    ends inside an outage is judged with the outage.
    """
    out: list[tuple[str, int, float | None]] = []
    outage_spans = [(_index(trace, s), _index(trace, e)) for s, e in trace.outages]
    for i in range(1, len(trace.t)):
        if trace.phase[i - 1] == "turn" and trace.phase[i] == "row":
            if not any(s <= i <= e for s, e in outage_spans):
                out.append(("turn", i, _reconverged_after(trace, i)))
    for _, end in outage_spans:
        i0 = _after_turn_end(trace, end)
        out.append(("outage", i0, _reconverged_after(trace, i0)))
    return out


def _side_switches(trace: RealisticTrace, settled: np.ndarray, cross: np.ndarray) -> int:
    """Outages after which the robot was, in a settled row, on the other side of the tractor."""
    sign = np.array([1.0 if m == "left" else -1.0 for m in trace.expected_mode])
    wrong = settled & (np.sign(cross + sign * paper_field.LAMBDA_M) != sign)
    switches = 0
    starts = [s for s, _ in trace.outages] + [math.inf]
    t = np.array(trace.t)
    for k, (_, end) in enumerate(trace.outages):
        window = (t >= end) & (t < starts[k + 1])
        switches += int(np.any(wrong & window))
    return switches


def metrics(trace: RealisticTrace, wall_s: float) -> dict[str, Any]:
    along, cross = _eq3_errors(trace)
    settled = _settled_rows(trace)
    recoveries = _recoveries(trace)
    times = [took for _, _, took in recoveries]
    distances = np.hypot(*(np.array(trace.tractor)[:, :2] - np.array(trace.robot)[:, :2]).T)
    rejoin = np.zeros(len(trace.t), dtype=bool)
    for (_, i0, took), (_, end) in zip(
        [r for r in recoveries if r[0] == "outage"], trace.outages, strict=True
    ):
        i_end = _index(trace, end)
        stop = i0 + round((took if took is not None else 30.0) / STEP_S)
        rejoin[i_end : stop + 1] = True
    turn_ok = np.array([p == "turn" for p in trace.phase]) & ~rejoin & ~np.array(trace.outage)
    errors = np.array(trace.slot_error_m)
    return {
        "rms_cross_track_straight_m": rounded(rms(list(cross[settled])), 4),
        "rms_along_track_straight_m": rounded(rms(list(along[settled])), 4),
        # Signed (minus: behind the slot): the paper's law lags v/k_pu on the straights.
        "mean_along_track_straight_m": rounded(float(along[settled].mean()), 3),
        "max_slot_error_turn_m": rounded(float(errors[turn_ok].max()), 3),
        "reconverge_s": None if None in times else rounded(max(times), 1),  # type: ignore[type-var]
        "min_separation_m": rounded(float(distances.min()), 2),
        "side_switches_after_outage": _side_switches(trace, settled, cross),
        "closest_approach_during_rejoin_m": rounded(float(distances[rejoin].min()), 2),
        "wall_s": rounded(wall_s, 2),
    }


def worst(seeds: list[dict[str, Any]]) -> dict[str, Any]:
    """Each figure at its worst over the seeds (None, "never", is the worst time)."""
    out: dict[str, Any] = {}
    for name in METRICS:
        values = [s[name] for s in seeds]
        if name in LOWER_IS_WORSE:
            out[name] = min(values)
        elif name in SIGNED:
            out[name] = max(values, key=abs)
        elif None in values:
            out[name] = None
        else:
            out[name] = max(values)
    return out


def run(
    settings: RealisticSettings | None = None, progress: TextIO | None = None
) -> dict[str, dict[str, Any]]:
    """Both controllers over the same seeds: {controller: {"worst": {...}, "seeds": [...]}}."""
    settings = settings or RealisticSettings()
    results: dict[str, dict[str, Any]] = {}
    for controller in ("default", "paper"):
        seeds = []
        for seed in range(1, settings.seeds + 1):
            wall_start = time.perf_counter()
            trace = run_seed(controller, seed, settings)
            figures = metrics(trace, time.perf_counter() - wall_start)
            seeds.append({"seed": seed, **figures})
            if progress is not None:
                print(f"  {controller} seed {seed}: {figures}", file=progress, flush=True)
        results[controller] = {"worst": worst(seeds), "seeds": seeds}
    return results
