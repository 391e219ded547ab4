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

import io
import math
from dataclasses import dataclass

import matplotlib
import numpy as np
import shapely
from django.core.cache import cache

from agents.control.follower import SlotFollower, field_mode, make_follower
from agents.control.kinematics import Limits, Pose
from agents.control.metrics import (
    RECONVERGED_HOLD_S,
    RECONVERGED_M,
    SETTLE_WINDOW_S,
    rms,
    rounded,
)
from agents.control.reference import LeaderState, reference_point, to_body
from agents.control.slot import TurnDetector
from agents.geo import wrap_angle
from fleet.shapes import polygon_from_geojson
from tasks.models import FINISHED_STATES, Task
from vehicles.commands import Command
from vehicles.models import TelemetrySample

matplotlib.use("Agg")  # a server has no display
import matplotlib.pyplot as plt  # noqa: E402

MIN_SAMPLES = 20  # of each vehicle, overlapping in time: about 4 s at 5 Hz
MAX_LEADER_GAP_S = 1.0  # farther than this from a leader sample, the leader is unknown
YAW_RATE_HALF_WINDOW_S = 0.5  # yaw rate from the heading over ±0.5 s: per-fix noise averaged
CACHE_S = 7 * 24 * 3600
FIGURES = ("figure13", "figure15")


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


# --- loading ---------------------------------------------------------------------------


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


def _rows(vehicle, task: Task) -> list[tuple]:
    start = task.started_at or task.created_at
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
    return _replay(task, robot, tractor, in_field, saturated, reported)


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


# --- figures-of-merit ----------------------------------------------------------------


def straight_mask(t_s: np.ndarray, in_turn: np.ndarray) -> np.ndarray:
    """In a row, and at least SETTLE_WINDOW_S after the start or the last turn."""
    since = np.empty(len(t_s))
    row_start = t_s[0]
    for i, turning in enumerate(in_turn):
        if turning:
            row_start = t_s[i]
        since[i] = t_s[i] - row_start
    return ~in_turn & (since >= SETTLE_WINDOW_S)


def turn_ends(in_turn: np.ndarray) -> list[int]:
    return [i for i in range(1, len(in_turn)) if in_turn[i - 1] and not in_turn[i]]


def reconverge_s(t_s, error_m, in_turn, end: int) -> float | None:
    """Seconds from a turn's end until the slot error stays under 0.2 m for 2 s.

    None when the next turn or the end of the session comes first.
    """
    for i in range(end, len(t_s)):
        if in_turn[i] or t_s[-1] < t_s[i] + RECONVERGED_HOLD_S:
            return None
        stop = int(np.searchsorted(t_s, t_s[i] + RECONVERGED_HOLD_S, side="right"))
        if np.all(error_m[i:stop] < RECONVERGED_M):
            return float(t_s[i] - t_s[end])
    return None


def _row_after_s(t_s, in_turn, end: int) -> float:
    later = np.nonzero(in_turn[end:])[0]
    last = end + later[0] - 1 if len(later) else len(t_s) - 1
    return float(t_s[last] - t_s[end])


def reconvergence_per_turn(session: Session, error_m: np.ndarray) -> list[float | None]:
    """Each judged turn's reconvergence in seconds, None where it never got back in time."""
    judged = []
    for end in turn_ends(session.in_turn):
        took = reconverge_s(session.t_s, error_m, session.in_turn, end)
        if took is None and _row_after_s(session.t_s, session.in_turn, end) < SETTLE_WINDOW_S:
            continue  # the session ended (or the next turn came) within the budget: unknown
        judged.append(None if took is None else rounded(took, 1))
    return judged


def joined_index(session: Session, error_m: np.ndarray) -> int | None:
    """The first sample from which the robot held within 0.2 m for 2 s (of `error_m`)."""
    t_s = session.t_s
    for i in range(len(t_s)):
        if t_s[-1] < t_s[i] + RECONVERGED_HOLD_S:
            return None
        stop = int(np.searchsorted(t_s, t_s[i] + RECONVERGED_HOLD_S, side="right"))
        if np.all(error_m[i:stop] < RECONVERGED_M):
            return i
    return None


def _after_join(session: Session, straight: np.ndarray) -> dict:
    """Along- and cross-track on the straights after the join: the robot first held
    equation (3) on its kept side within 0.2 m for 2 s (a slot half-way through a blend
    from follow-me to the field's side is not joined yet). A robot that never joined
    (the paper's law lags v/k_pu) is judged on all the straights."""
    along, cross = session.along_cross_m
    joined = joined_index(session, np.hypot(along, cross))
    after = straight.copy()
    if joined is not None:
        after[:joined] = False
    return {
        "joined_after_s": None if joined is None else rounded(float(session.t_s[joined]), 1),
        "rms_cross_track_straight_m": _rms(cross[after]),
        "rms_along_track_straight_m": _rms(along[after]),
        "mean_along_track_straight_m": rounded(float(along[after].mean()), 3)
        if after.any()
        else None,
    }


def figures_of_merit(session: Session) -> dict:
    """The scenario's metrics (agents.scenarios.paper_field.metrics) from recorded samples."""
    error = session.slot_error_m
    straight = straight_mask(session.t_s, session.in_turn)
    err_straight, err_turn = error[straight], error[session.in_turn]
    per_turn = reconvergence_per_turn(session, error)
    distance = session.distance_m
    flags = [f for f in session.saturated if f is not None]
    reported = session.reported_error_m[straight]
    return {
        "rms_slot_error_straight_m": _rms(err_straight),
        "max_slot_error_straight_m": _max(err_straight),
        "max_slot_error_turn_m": _max(err_turn),
        # The worst turn, as the scenario reports it: None ("never") if any turn never got back.
        "reconverge_s": None if None in per_turn else max(per_turn, default=None),  # type: ignore[type-var]
        "reconverge_per_turn_s": per_turn,
        "mean_leader_distance_m": rounded(float(distance.mean()), 2),
        "rms_heading_error_deg": rounded(math.degrees(rms(list(session.heading_error_rad))), 2),
        "saturated_fraction": rounded(sum(flags) / len(flags), 3) if flags else None,
        "min_separation_m": rounded(float(distance.min()), 2),
        # A check on the replay: what the robot itself measured against the slot it tracked.
        "rms_reported_slot_error_straight_m": _rms(reported[~np.isnan(reported)]),
        **_after_join(session, straight),
        "turns": len(per_turn),
        "samples": len(session.t_s),
        "duration_s": rounded(float(session.t_s[-1]), 1),
    }


def _rms(values: np.ndarray) -> float | None:
    return rounded(rms(list(values)), 4) if len(values) else None


def _max(values: np.ndarray) -> float | None:
    return rounded(float(values.max()), 3) if len(values) else None


def analyse_session(task: Task) -> dict:
    """JSON-able result for the job shell (tasks.jobs.render_session_analysis)."""
    result: dict = {"task": task.id}
    try:
        result["metrics"] = cached_metrics(task)
    except NotAnalysable as problem:
        result["error"] = str(problem)
    return result


# --- figures (the paper's Figures 13 and 15) -------------------------------------------


def figure_13_png(session: Session) -> bytes:
    """Both paths in UTM metres, the slot dotted."""
    fig, ax = plt.subplots(
        figsize=_map_size(np.vstack([session.tractor[:, :2], session.robot[:, :2]]))
    )
    ax.plot(session.tractor[:, 0], session.tractor[:, 1], "k-", lw=1.2, label="tractor")
    ax.plot(
        session.robot[:, 0],
        session.robot[:, 1],
        "-",
        lw=1.2,
        color="tab:blue",
        label="robot tractor",
    )
    ax.plot(
        session.slot[:, 0], session.slot[:, 1], ":", lw=0.8, color="grey", label="its slot (T_ref)"
    )
    ax.set_title(f"Figure 13: {_session_title(session.task)}", fontsize=10)
    ax.set_xlabel("UTM easting (m)")
    ax.set_ylabel("UTM northing (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    return _png(fig)


def _map_size(xy: np.ndarray, width_in: float = 10.0) -> tuple[float, float]:
    """A figure shaped like the drive, so equal axes do not leave half of it blank."""
    dx, dy = np.ptp(xy, axis=0)
    return width_in, float(np.clip(width_in * dy / max(dx, 1.0), 4.0, 10.0)) + 1.0


def figure_15_png(session: Session) -> bytes:
    """(a) distance, (b) orientation between tractor and robot; (c), (d) their speeds."""
    fig, axes = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
    t = session.t_s
    series = [
        ("(a) distance between the tractor and the robot", "m", session.distance_m),
        (
            "(b) orientation between the tractor and the robot",
            "deg",
            np.degrees(session.heading_error_rad),
        ),
        ("(c) tractor speed", "m/s", session.tractor_speed_mps),
        ("(d) robot speed", "m/s", session.robot_speed_mps),
        ("slot error |robot − T_ref| (not in the paper)", "m", session.slot_error_m),
    ]
    spans = _turn_spans(t, session.in_turn)
    for ax, (title, unit, values) in zip(axes, series, strict=True):
        ax.plot(t, values, color="k" if "tractor speed" in title else "tab:blue", lw=1)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, lw=0.3)
        for start, end in spans:
            ax.axvspan(start, end, color="0.9", zorder=0)
    axes[0].axhline(
        float((session.task.params or {}).get("lambda_m") or 7.0), color="grey", lw=0.6, ls="--"
    )
    axes[4].set_yscale("symlog", linthresh=0.1)
    axes[-1].set_xlabel("time since the start of the session (s); headland turns shaded")
    fig.suptitle(f"Figure 15: {_session_title(session.task)}", fontsize=11)
    return _png(fig)


def _session_title(task: Task) -> str:
    params = task.params or {}
    return (
        f"{task.vehicle} following {task.leader}, task {task.id} "
        f"({params.get('controller') or 'default'}, {params.get('mode')}, "
        f"λ = {params.get('lambda_m')} m)"
    )


def _turn_spans(t_s: np.ndarray, in_turn: np.ndarray) -> list[tuple[float, float]]:
    spans, start = [], None
    for t, turning in zip(t_s, in_turn, strict=True):
        if turning and start is None:
            start = t
        elif not turning and start is not None:
            spans.append((start, t))
            start = None
    if start is not None:
        spans.append((start, t_s[-1]))
    return spans


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()


# --- computed once, cached -------------------------------------------------------------


def _cache_key(task: Task, what: str) -> str:
    """Per task and sample count: a robot's buffered samples may still arrive after the end."""
    start, end = task.started_at or task.created_at, task.finished_at
    counts = [
        TelemetrySample.objects.filter(vehicle_id=v, t__gte=start, t__lte=end).count()
        if v is not None
        else 0
        for v in (task.vehicle_id, task.leader_id)
    ]
    return f"follow-analysis:{task.id}:{counts[0]}:{counts[1]}:{what}"


def cached_metrics(task: Task) -> dict:
    check_analysable(task)
    key = _cache_key(task, "metrics")
    found = cache.get(key)
    if found is None:
        found = figures_of_merit(load_session(task))
        cache.set(key, found, CACHE_S)
    return found


def cached_figure(task: Task, name: str) -> bytes:
    check_analysable(task)
    key = _cache_key(task, name)
    found = cache.get(key)
    if found is None:
        draw = figure_13_png if name == "figure13" else figure_15_png
        found = draw(load_session(task))
        cache.set(key, found, CACHE_S)
    return found
