"""Session analysis of a finished Follow leader task, from its recorded telemetry.

The same figures-of-merit and figures as the simulated paper drive
(agents.scenarios.paper_field, docs/leader_follower.md), computed from what the
tractor and the robot reported: the leader is interpolated onto the robot's
sample times, both go into the farm's UTM frame, and the slot is replayed from
the leader's track alone with the task's controller, mode and λ. For `paper`
that is equation (3); for `default` it is equation (3) in the rows (on the side
the follower keeps after each U-turn) and a shifted copy of the tractor's turn in
the headlands, exactly what the robot tracked.

Samples arrive at 5 Hz, not at the simulation's fixed 10 Hz step, so the
settle window and the reconvergence hold are measured in seconds of sample time.
Headings on record are true ones (compass degrees from true north); they go
into the farm's UTM grid with the meridian convergence, as the vehicles do.

Besides the slot error, the robot's offset from equation (3) on the side the
controller keeps (the default: the unworked side, right going up and left
coming back; the paper's law: the commanded side) is split into along-track
and cross-track, over the straights after the robot has joined (first held
that point within 0.2 m for 2 s), as the realistic scenario reports them.
"""

import math
from dataclasses import dataclass

import numpy as np
import shapely

from agents.control.follower import SlotFollower, field_mode, make_follower
from agents.control.kinematics import Limits, Pose
from agents.control.reference import LeaderState, reference_point, to_body
from agents.control.slot import TurnDetector
from agents.geo import wrap_angle
from fleet.shapes import polygon_from_geojson
from tasks.models import FINISHED_STATES, Task
from vehicles.commands import Command
from vehicles.models import TelemetrySample

MIN_SAMPLES = 20  # of each vehicle, overlapping in time: about 4 s at 5 Hz
MAX_LEADER_GAP_S = 1.0  # farther than this from a leader sample, the leader is unknown
YAW_RATE_HALF_WINDOW_S = 0.5  # yaw rate from the heading over ±0.5 s: per-fix noise averaged


class NotAnalysable(Exception):
    """Why this task has no analysis, in words for the farmer."""


@dataclass
class Session:
    """One follow-leader session on the robot's sample times (UTM metres, θ CCW from east)."""

    task: Task
    t_s: np.ndarray  # seconds since the first analysed sample
    tractor: np.ndarray  # (n, 3): x, y, theta
    robot: np.ndarray  # (n, 3)
    slot: np.ndarray  # (n, 2): the point the controller tracks (T_ref)
    kept: np.ndarray  # (n, 2): equation (3) on the side the controller keeps
    tractor_speed_mps: np.ndarray
    robot_speed_mps: np.ndarray
    in_turn: np.ndarray  # bool: the tractor is in a headland turn
    saturated: list[bool | None]  # as the robot reported it
    reported_error_m: np.ndarray  # the robot's own slot_error_m (NaN where it sent none)
    started_s: float = 0.0  # from the task's start to the first analysed sample

    @property
    def slot_error_m(self) -> np.ndarray:
        return np.hypot(*(self.slot - self.robot[:, :2]).T)

    @property
    def along_cross_m(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's offset from equation (3) on the kept side: along the tractor's
        heading (minus: behind) and across it (plus: to the left)."""
        along, cross = [], []
        for (px, py), (_, _, theta), (rx, ry, _) in zip(
            self.kept, self.tractor, self.robot, strict=True
        ):
            a, c = to_body(px, py, theta, rx, ry)
            along.append(a)
            cross.append(c)
        return np.array(along), np.array(cross)

    @property
    def distance_m(self) -> np.ndarray:
        return np.hypot(*(self.tractor[:, :2] - self.robot[:, :2]).T)

    @property
    def heading_error_rad(self) -> np.ndarray:
        return np.array([wrap_angle(a) for a in self.robot[:, 2] - self.tractor[:, 2]])


def check_analysable(task: Task) -> None:
    if task.kind != Command.FOLLOW_LEADER:
        raise NotAnalysable(
            f"task {task.id} is a {task.get_kind_display()} task, not Follow leader"
        )
    if task.state not in FINISHED_STATES or task.finished_at is None:
        raise NotAnalysable(
            f"task {task.id} is still {task.state}: it can be analysed once it ends"
        )
    if task.leader is None:
        raise NotAnalysable(f"task {task.id} has no leader tractor on record any more")


def _task_start(task: Task):
    return task.started_at or task.created_at


def _rows(vehicle, task: Task) -> list[tuple]:
    start = _task_start(task)
    samples = TelemetrySample.objects.for_track(vehicle, start, task.finished_at).filter(
        heading__isnull=False
    )
    return list(samples.values_list("t", "lat", "lon", "heading", "speed", "extras"))


def load_session(task: Task) -> Session:
    """The session's samples, aligned and in metres; NotAnalysable says why not."""
    check_analysable(task)
    robot_rows, leader_rows = _rows(task.vehicle, task), _rows(task.leader, task)
    if len(robot_rows) < MIN_SAMPLES or len(leader_rows) < MIN_SAMPLES:
        raise NotAnalysable(
            f"too few samples to analyse: {len(robot_rows)} from {task.vehicle} and "
            f"{len(leader_rows)} from {task.leader} (at least {MIN_SAMPLES} of each)"
        )
    origin = robot_rows[0][0]
    frame = task.vehicle.farm.frame()
    robot = _track(robot_rows, origin, frame)
    leader = _track(leader_rows, origin, frame)
    keep = _near_leader(robot["t"], leader["t"])
    if keep.sum() < MIN_SAMPLES:
        raise NotAnalysable("the tractor's and the robot's samples hardly overlap in time")
    robot = {k: v[keep] for k, v in robot.items()}
    extras = [r[5] or {} for r, k in zip(robot_rows, keep, strict=True) if k]
    saturated = [_flag(e) for e in extras]
    reported = np.array([_number(e.get("slot_error_m")) for e in extras])
    tractor = _leader_at(leader, robot["t"])
    in_field = _in_field(task, leader_rows, leader["t"], robot["t"])
    session = _replay(task, robot, tractor, in_field, saturated, reported)
    # The join counts from the task's start, even if the analysis starts a little later.
    session.started_s = (origin - _task_start(task)).total_seconds() + float(robot["t"][0])
    return session


def _track(rows: list[tuple], origin, frame) -> dict[str, np.ndarray]:
    lats = np.array([r[1] for r in rows])
    lons = np.array([r[2] for r in rows])
    x, y = frame.many_to_xy(lats, lons)
    # True headings on record; the grid's, for the replay (agents.geo).
    theta = np.unwrap([frame.theta_from_true(r[3], r[1], r[2]) for r in rows])
    return {
        "t": np.array([(r[0] - origin).total_seconds() for r in rows]),
        "x": np.asarray(x),
        "y": np.asarray(y),
        "theta": theta,  # unwrapped, so it can be interpolated
        "v": np.array([r[4] or 0.0 for r in rows]),
    }


def _near_leader(robot_t: np.ndarray, leader_t: np.ndarray) -> np.ndarray:
    """Robot samples with a leader sample within MAX_LEADER_GAP_S on both sides."""
    after = np.searchsorted(leader_t, robot_t)
    inside = (after > 0) & (after < len(leader_t))
    after = np.clip(after, 1, len(leader_t) - 1)
    gap = np.maximum(robot_t - leader_t[after - 1], leader_t[after] - robot_t)
    return inside & (gap <= MAX_LEADER_GAP_S) | np.isin(robot_t, leader_t)


def _leader_at(leader: dict[str, np.ndarray], t: np.ndarray) -> dict[str, np.ndarray]:
    lt, theta = leader["t"], leader["theta"]
    h = YAW_RATE_HALF_WINDOW_S
    omega = (np.interp(t + h, lt, theta) - np.interp(t - h, lt, theta)) / (2 * h)
    return {
        "x": np.interp(t, lt, leader["x"]),
        "y": np.interp(t, lt, leader["y"]),
        "theta": np.interp(t, lt, theta),
        "v": np.interp(t, lt, leader["v"]),
        "omega": omega,
    }


def _in_field(task: Task, leader_rows, leader_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The tractor is on one of the farm's fields: where the robot leaves follow-me.

    The tractor's pose stream says so itself; its telemetry does not, so the
    farm's field boundaries stand in. With no fields on record, it is all field.
    """
    fields = [polygon_from_geojson(f.boundary) for f in task.vehicle.farm.fields.all()]
    if not fields:
        return np.ones(len(t), dtype=bool)
    area = shapely.union_all(fields)
    flags = shapely.contains_xy(area, [r[2] for r in leader_rows], [r[1] for r in leader_rows])
    before = np.clip(np.searchsorted(leader_t, t, side="right") - 1, 0, len(leader_t) - 1)
    return np.asarray(flags)[before]


def _flag(extras: dict) -> bool | None:
    value = extras.get("saturated")
    return None if value is None else bool(value)


def _number(value) -> float:
    return float(value) if isinstance(value, int | float) else math.nan


def _replay(task: Task, robot, tractor, in_field, saturated, reported) -> Session:
    """Run the task's controller on the recorded leader to know where its slot was."""
    params = task.params or {}
    mode, lambda_m = str(params.get("mode") or "right"), float(params.get("lambda_m") or 7.0)
    follower = make_follower(
        params.get("controller") or "default", Limits(max_speed_mps=task.vehicle.max_speed_mps)
    )
    turns = TurnDetector()
    t = robot["t"]
    dts = np.diff(t, prepend=t[0] - (np.median(np.diff(t)) if len(t) > 1 else 0.2))
    slot, kept = np.zeros((len(t), 2)), np.zeros((len(t), 2))
    in_turn = np.zeros(len(t), dtype=bool)
    for i, dt in enumerate(dts):
        leader = LeaderState(*(float(tractor[k][i]) for k in ("x", "y", "theta", "v", "omega")))
        pose = Pose(float(robot["x"][i]), float(robot["y"][i]), float(robot["theta"][i]))
        now_mode = field_mode(mode, bool(in_field[i]))
        follower.command(pose, leader, now_mode, lambda_m, float(dt))
        ref = follower.slot_pose(leader)
        slot[i] = ref.x, ref.y
        side = follower.effective_mode if isinstance(follower, SlotFollower) else now_mode
        kept[i] = reference_point(leader, side, lambda_m)
        turns.update(leader, float(dt))
        in_turn[i] = turns.in_turn
    return Session(
        task=task,
        t_s=t - t[0],
        tractor=np.column_stack([tractor["x"], tractor["y"], tractor["theta"]]),
        robot=np.column_stack([robot["x"], robot["y"], robot["theta"]]),
        slot=slot,
        kept=kept,
        tractor_speed_mps=tractor["v"],
        robot_speed_mps=robot["v"],
        in_turn=in_turn,
        saturated=saturated,
        reported_error_m=reported,
    )
