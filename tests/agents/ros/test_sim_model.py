"""The simulated ROS robot's body: the agents' kinematics, a base-controller timeout."""

import math

import pytest

from agents.ros.sim_model import SimRobotModel

FARM = (60.8707, 10.6108)


def drive(model: SimRobotModel, u: float, r: float, seconds: float, t0: float = 0.0) -> float:
    t = t0
    for _ in range(round(seconds / 0.02)):
        model.on_twist(u, r, t)
        t += 0.02
        model.step(0.02, t)
    return t


def test_a_twist_moves_the_robot_the_way_it_faces_within_its_limits():
    model = SimRobotModel(*FARM, heading_deg=90.0)
    drive(model, 5.0, 0.0, 10.0)
    east, north = model.odom_xy()
    assert east > 10.0 and abs(north) < 1e-6
    assert model.speed_mps == pytest.approx(1.8)  # the kinematic model's speed limit
    assert model.latlon()[1] > FARM[1] and model.heading_deg == pytest.approx(90.0, abs=1e-3)
    assert model.battery_pct < 100.0


def test_a_stale_twist_counts_as_zero_like_a_real_base_controller():
    model = SimRobotModel(*FARM, heading_deg=0.0, cmd_timeout_s=0.5)
    t = drive(model, 1.0, 0.0, 3.0)
    for _ in range(200):  # no Twist for 4 s
        t += 0.02
        model.step(0.02, t)
    assert model.speed_mps < 0.01


def test_a_nan_twist_is_ignored():
    model = SimRobotModel(*FARM, heading_deg=0.0)
    model.on_twist(float("nan"), 0.0, 0.0)
    model.step(1.0, 0.1)
    assert model.odom_xy() == (0.0, 0.0)


def test_it_reports_true_headings_and_yaw_from_true_east_while_it_moves_in_the_grid():
    model = SimRobotModel(*FARM, heading_deg=0.0)  # true north
    assert model.heading_deg == pytest.approx(0.0, abs=1e-9)
    assert model.yaw_rad == pytest.approx(math.pi / 2, abs=1e-9)  # REP 103: from true east
    # In the UTM grid the same robot points 1.41° west of grid north (the convergence).
    assert math.degrees(model.pose.theta) == pytest.approx(90.0 + 1.407, abs=1e-3)
    drive(model, 1.0, 0.0, 10.0)
    east, north = model.odom_xy()  # odom's axes are the yaw's: true east and north
    assert abs(east) < 1e-3 and north > 5.0
