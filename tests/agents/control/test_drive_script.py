import math

import pytest

from agents.control.drive_script import (
    ROW_SPEED_MPS,
    TURN_SPEED_MPS,
    DriveSegment,
    FieldLayout,
    ScriptedDriver,
    drive_path,
    drive_poses,
    field_drive,
    u_turn,
)
from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.pure_pursuit import PurePursuit


def end_of(pieces: list[tuple[float, float]]) -> Pose:
    segments = [DriveSegment("turn", length, k, 1.0, 0) for length, k in pieces]
    *_, (pose, _) = drive_poses(segments, Pose(0.0, 0.0, math.pi / 2), spacing_m=0.05)
    return pose


@pytest.mark.parametrize("spacing_m", [12.0, 14.0, 21.0, 7.0, 4.0])
def test_a_u_turn_lands_on_the_next_row_facing_back(spacing_m: float) -> None:
    # Heading north, rows advancing east (a right-hand turn), R = 6 m.
    pose = end_of(u_turn(spacing_m, radius_m=6.0, turn_sign=-1.0))
    assert pose.x == pytest.approx(spacing_m, abs=0.01)
    assert pose.y == pytest.approx(0.0, abs=0.01)
    assert abs(pose.theta) == pytest.approx(math.pi / 2, abs=1e-3)
    assert pose.theta < 0  # heading south


def test_turns_alternate_in_a_back_and_forth_field() -> None:
    layout = FieldLayout(0.0, 0.0, math.pi / 2, 100.0, 4, 14.0, advance="right")
    turns = [s for s in field_drive(layout) if s.kind == "turn" and s.curvature_1pm]
    signs = [math.copysign(1.0, s.curvature_1pm) for s in turns]
    assert signs == [-1.0, -1.0, 1.0, 1.0, -1.0, -1.0]  # right, left, right


def test_the_field_from_its_corners() -> None:
    layout = FieldLayout.from_corners((0.0, 0.0), (0.0, 100.0), (-45.0, 100.0), 14.0)
    assert layout.rows == 4
    assert layout.advance == "left"
    assert layout.row_length_m == pytest.approx(100.0)
    assert layout.row_heading_rad == pytest.approx(math.pi / 2)


def test_the_driver_keeps_6_kmh_in_rows_speeds_up_in_turns_and_stops_at_the_end() -> None:
    layout = FieldLayout(0.0, 0.0, math.pi / 2, 60.0, 2, 14.0, advance="right")
    driver = ScriptedDriver(field_drive(layout), layout.start_pose)
    speeds: dict[str, list[float]] = {"row": [], "turn": []}
    while not driver.done:
        state = driver.step(0.1)
        speeds[driver.segment.kind].append(state.v)
    assert speeds["row"][200] == pytest.approx(ROW_SPEED_MPS)
    assert max(speeds["row"]) < TURN_SPEED_MPS  # it slows down again as the row begins
    assert max(speeds["turn"]) == pytest.approx(TURN_SPEED_MPS)
    # Second row ends 14 m east of the first one's start, facing south.
    assert driver.pose.x == pytest.approx(14.0, abs=0.3)
    assert driver.pose.y == pytest.approx(0.0, abs=0.3)
    assert driver.v == 0.0


def test_a_tractor_can_drive_the_script_closed_loop_with_pure_pursuit() -> None:
    layout = FieldLayout(0.0, 0.0, math.pi / 2, 40.0, 2, 14.0, advance="right")
    path, speeds = drive_path(field_drive(layout), layout.start_pose)
    tracker = PurePursuit(path, max_speed_mps=2.5, speeds=speeds)
    tractor = DiffDrive(layout.start_pose, Limits(max_speed_mps=3.0))
    worst_m = 0.0
    for _ in range(1500):
        u, r = tracker.command(tractor.pose)
        if tracker.done:
            break
        tractor.step(u, r, 0.1)
        worst_m = max(worst_m, abs(tracker.cross_track_error_m))
    assert tracker.done
    assert worst_m < 0.5
