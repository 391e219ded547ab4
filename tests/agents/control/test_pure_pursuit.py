import math

import pytest

from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.pure_pursuit import PurePursuit

DT = 0.1


def run(tracker: PurePursuit, robot: DiffDrive, max_s: float = 300.0) -> list[dict[str, float]]:
    """Drive until done; the trace of pose, speeds, cross-track error and progress."""
    trace = []
    for _ in range(round(max_s / DT)):
        u, r = tracker.command(robot.pose)
        if tracker.done:
            break
        robot.step(u, r, DT)
        trace.append(
            {
                "x": robot.pose.x,
                "y": robot.pose.y,
                "u_cmd": u,
                "u": robot.u,
                "xte": tracker.cross_track_error_m,
                "progress": tracker.progress,
            }
        )
    return trace


def u_turn_path(radius_m: float = 6.0, row_m: float = 30.0) -> list[tuple[float, float]]:
    """North along x=0, a right-hand semicircle, south along x=2R."""
    path = [(0.0, float(y)) for y in range(0, int(row_m) + 1)]
    for k in range(1, 36):
        phi = math.pi * k / 36
        path.append((radius_m - radius_m * math.cos(phi), row_m + radius_m * math.sin(phi)))
    path += [(2 * radius_m, row_m - float(y)) for y in range(0, int(row_m) + 1)]
    return path


def test_it_arrives_at_the_end_of_a_two_point_path_from_one_metre_off() -> None:
    tracker = PurePursuit([(0.0, 0.0), (40.0, 0.0)], max_speed_mps=1.8)
    robot = DiffDrive(Pose(0.0, 1.0, 0.0), Limits())
    trace = run(tracker, robot)
    assert tracker.done
    assert tracker.progress == 1.0
    assert math.hypot(robot.pose.x - 40.0, robot.pose.y) <= 0.5 + 0.2
    # Converged onto the line well before the end.
    late = [abs(p["xte"]) for p in trace if 20.0 < p["x"] < 35.0]
    assert max(late) < 0.05
    assert max(p["u"] for p in trace) == pytest.approx(1.8, abs=0.01)


def test_progress_only_grows() -> None:
    tracker = PurePursuit(u_turn_path(), max_speed_mps=1.8)
    trace = run(tracker, DiffDrive(Pose(0.0, 0.0, math.pi / 2), Limits()))
    progress = [p["progress"] for p in trace]
    assert all(b >= a for a, b in zip(progress, progress[1:], strict=False))
    assert progress[-1] > 0.95


def test_it_turns_round_smoothly_when_the_path_starts_behind_it() -> None:
    tracker = PurePursuit([(0.0, 0.0), (-30.0, 0.0)], max_speed_mps=1.8)
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), Limits())
    trace = run(tracker, robot)
    assert tracker.done
    assert all(p["u_cmd"] >= 0.0 for p in trace)  # no blind reversing
    # It swung round on a tight circle: never more than a couple of metres off.
    assert max(p["x"] for p in trace) < 2.0
    assert max(abs(p["y"]) for p in trace) < 2.0


def test_it_follows_a_headland_u_turn_without_cutting_to_the_other_leg() -> None:
    tracker = PurePursuit(u_turn_path(radius_m=6.0), max_speed_mps=1.8)
    robot = DiffDrive(Pose(0.0, 0.0, math.pi / 2), Limits())
    trace = run(tracker, robot)
    assert tracker.done
    assert math.hypot(robot.pose.x - 12.0, robot.pose.y) < 0.7
    assert max(abs(p["xte"]) for p in trace) < 0.5
    assert min(p["x"] for p in trace) > -0.5  # never swung wide of the first leg


def test_it_slows_for_a_turn_tighter_than_its_yaw_rate_allows_at_full_speed() -> None:
    tracker = PurePursuit(u_turn_path(radius_m=2.5), max_speed_mps=1.8)
    trace = run(tracker, DiffDrive(Pose(0.0, 0.0, math.pi / 2), Limits()))
    assert tracker.done
    in_turn = [p["u"] for p in trace if p["y"] > 31.0]
    on_row = [p["u"] for p in trace if 10.0 < p["y"] < 20.0 and p["x"] < 1.0]
    assert max(in_turn) < 0.8 * min(on_row)
    assert max(abs(p["xte"]) for p in trace) < 0.5


def test_it_respects_a_speed_given_per_waypoint() -> None:
    path = [(0.0, 0.0), (20.0, 0.0), (40.0, 0.0), (60.0, 0.0)]
    tracker = PurePursuit(path, max_speed_mps=1.8, speeds=[None, 0.5, None, None])
    trace = run(tracker, DiffDrive(Pose(0.0, 0.0, 0.0), Limits()))
    assert max(p["u"] for p in trace if 23.0 < p["x"] < 38.0) <= 0.5 + 1e-6
    assert max(p["u"] for p in trace if 5.0 < p["x"] < 17.0) > 1.5


def test_a_path_needs_a_point() -> None:
    with pytest.raises(ValueError):
        PurePursuit([], max_speed_mps=1.8)


def test_a_single_point_is_a_go_to() -> None:
    tracker = PurePursuit([(10.0, 5.0)], max_speed_mps=1.8)
    run(tracker, DiffDrive(Pose(0.0, 0.0, 0.0), Limits()))
    assert tracker.done
