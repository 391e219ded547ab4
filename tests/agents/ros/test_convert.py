"""ROS conventions (REP 103 yaw, 0..1 battery, NavSatStatus) into the agents' terms."""

import math

import pytest

from agents.hardware.interface import FIX_FLOAT, FIX_GNSS, FIX_NONE, FIX_RTK
from agents.ros.config import Gnss
from agents.ros.convert import (
    battery_pct,
    compass_from_yaw,
    fix_quality,
    horizontal_sigma_m,
    quaternion_from_yaw,
    valid_latlon,
    yaw_from_quaternion,
)


@pytest.mark.parametrize("yaw", [0.0, 0.5, math.pi / 2, 3.0, -2.0])
def test_yaw_survives_a_quaternion_round_trip(yaw):
    assert yaw_from_quaternion(*quaternion_from_yaw(yaw)) == pytest.approx(yaw)


def test_a_nan_or_all_zero_quaternion_has_no_yaw():
    assert yaw_from_quaternion(0.0, 0.0, 0.0, 0.0) is None
    assert yaw_from_quaternion(0.0, 0.0, float("nan"), 1.0) is None


@pytest.mark.parametrize(
    ("yaw", "convention", "offset", "compass"),
    [
        (0.0, "enu", 0.0, 90.0),  # REP 103: yaw 0 faces east
        (math.pi / 2, "enu", 0.0, 0.0),  # counter-clockwise a quarter: north
        (-math.pi / 2, "enu", 0.0, 180.0),
        (math.pi / 2, "ned", 0.0, 90.0),  # NED yaw is already a compass bearing
        (0.0, "enu", -5.0, 85.0),
    ],
)
def test_a_yaw_becomes_the_compass_heading_the_wire_speaks(yaw, convention, offset, compass):
    assert compass_from_yaw(yaw, convention, offset) == pytest.approx(compass)


def test_only_an_rtk_status_with_rtk_accuracy_may_steer():
    rules = Gnss(rtk_min_status=2, max_sigma_m=0.1)
    assert fix_quality(-1, 0.01, rules) == FIX_NONE
    assert fix_quality(0, 0.01, rules) == FIX_GNSS
    assert fix_quality(1, 0.01, rules) == FIX_GNSS
    assert fix_quality(2, 0.5, rules) == FIX_FLOAT
    assert fix_quality(2, 0.02, rules) == FIX_RTK
    assert fix_quality(2, None, rules) == FIX_RTK  # a driver that gives no covariance


def test_the_horizontal_sigma_comes_from_a_known_covariance_only():
    assert horizontal_sigma_m([0.0004, 0, 0, 0, 0.0009, 0, 0, 0, 1], 2) == pytest.approx(0.03)
    assert horizontal_sigma_m([0.0004, 0, 0, 0, 0.0009, 0, 0, 0, 1], 0) is None


def test_nan_and_off_the_globe_positions_are_not_positions():
    assert valid_latlon(60.87, 10.61)
    assert not valid_latlon(float("nan"), 10.61)
    assert not valid_latlon(60.87, float("inf"))
    assert not valid_latlon(91.0, 10.61)


def test_battery_fraction_becomes_percent_with_fallbacks():
    nan = float("nan")
    assert battery_pct(0.81, nan, nan) == pytest.approx(81.0)
    assert battery_pct(81.0, nan, nan) == pytest.approx(81.0)  # a driver that sends percent
    assert battery_pct(nan, 30.0, 40.0) == pytest.approx(75.0)
    assert battery_pct(nan, nan, nan) is None
