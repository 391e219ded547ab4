import math

import pytest

from agents.control.kinematics import DiffDrive, Limits, Pose


def drive(robot: DiffDrive, u: float, r: float, seconds: float, dt: float = 0.05) -> None:
    for _ in range(round(seconds / dt)):
        robot.step(u, r, dt)


def test_it_reaches_the_commanded_speed_after_the_lag() -> None:
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), Limits())
    drive(robot, 1.0, 0.0, 10.0)
    assert robot.u == pytest.approx(1.0, abs=1e-3)
    assert robot.pose.y == pytest.approx(0.0, abs=1e-9)
    # Acceleration 0.8 m/s² to 1 m/s, then lag: about 1 m short of 10 m.
    assert 8.5 < robot.pose.x < 9.6


def test_it_never_exceeds_the_speed_limit_forwards_or_half_of_it_in_reverse() -> None:
    limits = Limits(max_speed_mps=1.8)
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), limits)
    drive(robot, 10.0, 0.0, 10.0)
    assert robot.u == pytest.approx(1.8, abs=1e-6)
    drive(robot, -10.0, 0.0, 15.0)
    assert robot.u == pytest.approx(-0.9, abs=1e-6)


def test_it_accelerates_no_faster_than_its_limit() -> None:
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), Limits(max_accel_mps2=0.8, lag_s=0.0))
    robot.step(1.8, 0.0, 0.5)
    assert robot.u == pytest.approx(0.4, abs=1e-9)


def test_it_clamps_the_yaw_rate() -> None:
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), Limits(max_yaw_rate_rps=0.6))
    drive(robot, 0.0, 5.0, 3.0)
    assert robot.r == pytest.approx(0.6, abs=1e-4)
    assert robot.u == 0.0


def test_it_drives_an_exact_circle_without_lag() -> None:
    limits = Limits(max_accel_mps2=1e9, lag_s=0.0)
    robot = DiffDrive(Pose(0.0, 0.0, 0.0), limits)
    robot.u, robot.r = 1.0, 0.5  # already moving, so the midpoint rule is exact
    # Half a turn at 1 m/s and 0.5 rad/s: a semicircle of radius 2 m to the left.
    drive(robot, 1.0, 0.5, math.pi / 0.5, dt=math.pi / 0.5 / 600)
    assert robot.pose.x == pytest.approx(0.0, abs=1e-6)
    assert robot.pose.y == pytest.approx(4.0, abs=1e-6)
    assert abs(robot.pose.theta) == pytest.approx(math.pi, abs=1e-6)


def test_one_long_step_matches_many_short_ones() -> None:
    one = DiffDrive(Pose(1.0, 2.0, 0.3), Limits())
    many = DiffDrive(Pose(1.0, 2.0, 0.3), Limits())
    one.step(1.5, 0.4, 1.0)
    drive(many, 1.5, 0.4, 1.0, dt=0.01)
    assert one.pose.x == pytest.approx(many.pose.x, abs=1e-3)
    assert one.pose.y == pytest.approx(many.pose.y, abs=1e-3)
    assert one.pose.theta == pytest.approx(many.pose.theta, abs=1e-3)


def test_a_zero_step_changes_nothing() -> None:
    robot = DiffDrive(Pose(1.0, 2.0, 0.3), Limits())
    pose = robot.step(1.0, 0.5, 0.0)
    assert (pose.x, pose.y, pose.theta) == (1.0, 2.0, 0.3)
    assert robot.u == 0.0
