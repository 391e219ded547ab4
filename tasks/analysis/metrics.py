"""The figures of merit of a Follow leader session (as agents.scenarios.paper_field
reports them for a simulated drive): the join (the robot's drive from where it started
until it first held its place), and apart from it the following: slot error on the
straights and in the turns, reconvergence after each turn, along- and cross-track offset.

The scenarios start the robot at rest in its slot, so they have no join; a real session
starts wherever the robot stood, perhaps in the yard, and that drive is not following."""

import math

import numpy as np

from agents.control.metrics import (
    RECONVERGED_HOLD_S,
    RECONVERGED_M,
    SETTLE_WINDOW_S,
    rms,
    rounded,
)
from tasks.analysis.load import Session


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


def reconvergence_per_turn(
    session: Session, error_m: np.ndarray, following: np.ndarray
) -> list[float | None]:
    """Each judged turn's reconvergence in seconds, None where it never got back in time.

    Only turns that end while following: a headland the tractor turned while the robot
    was still on its way to join says nothing of how it follows."""
    judged = []
    for end in turn_ends(session.in_turn):
        if not following[end]:
            continue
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


def join_index(session: Session, along: np.ndarray, cross: np.ndarray) -> int | None:
    """The end of the join: the robot first held equation (3) on its kept side within
    0.2 m for 2 s (a slot half-way through a blend from follow-me to the field's side is
    not joined yet). Before it, the robot was on its way from where it started."""
    return joined_index(session, np.hypot(along, cross))


def following_mask(samples: int, joined: int | None) -> np.ndarray:
    """The samples that judge the following: from the join on. A robot that never joined
    (the paper's law lags v/k_pu) is judged on the whole session, as the scenario is."""
    following = np.ones(samples, dtype=bool)
    if joined is not None:
        following[:joined] = False
    return following


def path_length_m(xy: np.ndarray, step_m: float = 0.5) -> float:
    """How far along the fixes `xy` the robot drove, counted each time it has moved
    step_m from the last fix counted: a standing robot's centimetres of GNSS jitter,
    five times a second, would otherwise add up to metres."""
    if len(xy) < 2:
        return 0.0
    driven, last = 0.0, xy[0]
    for point in xy[1:]:
        step = float(np.hypot(*(point - last)))
        if step >= step_m:
            driven, last = driven + step, point
    return driven + float(np.hypot(*(xy[-1] - last)))


def _join(session: Session, joined: int | None) -> dict:
    """The join apart from the following: how long from the task's start, how far driven."""
    if joined is None:
        return {"joined_after_s": None, "join_s": None, "join_distance_m": None}
    t_s = session.t_s
    return {
        # On the figures' time axis (since the first analysed sample).
        "joined_after_s": rounded(float(t_s[joined]), 1),
        "join_s": rounded(session.started_s + float(t_s[joined]), 1),
        "join_distance_m": rounded(path_length_m(session.robot[: joined + 1, :2]), 1),
    }


def _along_cross(along: np.ndarray, cross: np.ndarray, after: np.ndarray) -> dict:
    """Along- and cross-track on the straights while following, as the realistic
    scenario reports them."""
    return {
        "rms_cross_track_straight_m": _rms(cross[after]),
        "rms_along_track_straight_m": _rms(along[after]),
        "mean_along_track_straight_m": rounded(float(along[after].mean()), 3)
        if after.any()
        else None,
    }


def _slot_error(session: Session, straight: np.ndarray, following: np.ndarray) -> dict:
    """The slot error while following: in the rows, in the turns, and after each turn."""
    error = session.slot_error_m
    per_turn = reconvergence_per_turn(session, error, following)
    reported = session.reported_error_m[straight]
    return {
        "rms_slot_error_straight_m": _rms(error[straight]),
        "max_slot_error_straight_m": _max(error[straight]),
        "max_slot_error_turn_m": _max(error[session.in_turn & following]),
        # The worst turn, as the scenario reports it: None ("never") if any turn never got back.
        "reconverge_s": None if None in per_turn else max(per_turn, default=None),  # type: ignore[type-var]
        "reconverge_per_turn_s": per_turn,
        # A check on the replay: what the robot itself measured against the slot it tracked.
        "rms_reported_slot_error_straight_m": _rms(reported[~np.isnan(reported)]),
        "turns": len(per_turn),
    }


def _beside_the_tractor(session: Session, following: np.ndarray) -> dict:
    distance = session.distance_m
    flags = [
        f for f, kept in zip(session.saturated, following, strict=True) if kept and f is not None
    ]
    return {
        "mean_leader_distance_m": rounded(float(distance[following].mean()), 2),
        "rms_heading_error_deg": rounded(
            math.degrees(rms(list(session.heading_error_rad[following]))), 2
        ),
        "saturated_fraction": rounded(sum(flags) / len(flags), 3) if flags else None,
        # Over the whole session, the join included: the closest it came is a safety figure.
        "min_separation_m": rounded(float(distance.min()), 2),
    }


def figures_of_merit(session: Session) -> dict:
    """The scenario's metrics (agents.scenarios.paper_field.metrics) from recorded samples,
    with the join (from the task's start until the robot first held its place) apart:
    the following's figures count only the samples after it."""
    along, cross = session.along_cross_m
    joined = join_index(session, along, cross)
    following = following_mask(len(session.t_s), joined)
    straight = straight_mask(session.t_s, session.in_turn) & following
    return {
        **_join(session, joined),
        **_slot_error(session, straight, following),
        **_beside_the_tractor(session, following),
        **_along_cross(along, cross, straight),
        "samples": len(session.t_s),
        "duration_s": rounded(float(session.t_s[-1]), 1),
    }


def _rms(values: np.ndarray) -> float | None:
    return rounded(rms(list(values)), 4) if len(values) else None


def _max(values: np.ndarray) -> float | None:
    return rounded(float(values.max()), 3) if len(values) else None
