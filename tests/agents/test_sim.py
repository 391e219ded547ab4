"""The simulated vehicle: kinematics limits, RTK-like noise, battery, camera."""

import io
import math
import statistics

import pytest
from PIL import Image

from agents.geo import UtmFrame
from agents.hardware.sim import BatteryModel, SimVehicle

FARM = (60.8707, 10.6108)


def drive(vehicle: SimVehicle, u: float, r: float, seconds: float, dt: float = 0.05) -> None:
    vehicle.drive.command(u, r)
    for _ in range(round(seconds / dt)):
        vehicle.step(dt)


def test_the_robot_never_exceeds_its_speed_limit_and_accelerates_gradually():
    vehicle = SimVehicle("Alsvinn", *FARM, heading_deg=90.0)
    drive(vehicle, 5.0, 0.0, 1.0)
    assert 0.3 < vehicle.speed_mps <= 0.8 + 1e-9  # at most 0.8 m/s² for 1 s
    drive(vehicle, 5.0, 0.0, 10.0)
    assert vehicle.speed_mps == pytest.approx(1.8, abs=1e-6)


def test_true_east_means_the_robot_moves_along_its_parallel_not_along_the_grid():
    vehicle = SimVehicle("Alsvinn", *FARM, heading_deg=90.0, gnss_sigma_m=0.0)
    drive(vehicle, 1.0, 0.0, 10.0)
    fix = vehicle.pose.fix()
    assert fix.heading_deg == pytest.approx(90.0, abs=1e-3) and fix.lon > FARM[1] + 1e-4
    assert fix.lat == pytest.approx(FARM[0], abs=2e-8)  # within 2 mm north or south
    # In the UTM grid the same drive points 1.41° north of grid east (the convergence).
    assert math.degrees(vehicle.true_pose.theta) == pytest.approx(1.407, abs=0.001)


def test_the_fix_reports_true_headings_where_the_grid_is_turned_most():
    # Norway's zone 32 reaches 4° E: 5° west of its central meridian, γ = -4.33°.
    vehicle = SimVehicle("Bergen", 60.0, 4.0, heading_deg=0.0, gnss_sigma_m=0.0)
    assert vehicle.frame.epsg == 32632
    assert vehicle.pose.fix().heading_deg == pytest.approx(0.0, abs=1e-6)
    assert math.degrees(vehicle.true_pose.theta) == pytest.approx(90.0 - 4.333, abs=0.001)


def test_gnss_noise_is_like_rtk_about_two_centimetres():
    vehicle = SimVehicle("Alsvinn", *FARM, heading_deg=0.0, seed=7)
    frame = UtmFrame.around(*FARM)
    truth = vehicle.true_pose
    errors = []
    for _ in range(400):
        fix = vehicle.pose.fix()
        x, y = frame.to_xy(fix.lat, fix.lon)
        errors.append(x - truth.x)
    assert 0.01 < statistics.pstdev(errors) < 0.03
    assert vehicle.pose.fix().usable_for_control


def test_the_battery_drains_with_distance_and_time_and_charges_while_plugged():
    battery = BatteryModel(
        level=50.0, drain_pct_per_m=0.1, drain_pct_per_s=0.01, charge_pct_per_s=1.0
    )
    battery.step(distance_m=10.0, dt_s=10.0)
    assert battery.level_pct() == pytest.approx(50.0 - 1.0 - 0.1)
    battery.set_plugged(True)
    battery.step(distance_m=0.0, dt_s=100.0)
    assert battery.level_pct() == 100.0 and battery.plugged


def test_driving_drains_more_than_standing():
    moving = SimVehicle("A", *FARM, heading_deg=0.0, battery=BatteryModel(level=80.0))
    standing = SimVehicle("B", *FARM, heading_deg=0.0, battery=BatteryModel(level=80.0))
    drive(moving, 1.8, 0.0, 60.0)
    drive(standing, 0.0, 0.0, 60.0)
    assert moving.battery.level_pct() < standing.battery.level_pct() < 80.0
    assert moving.odometer_m > 90.0


def test_the_turn_rate_is_limited():
    vehicle = SimVehicle("Alsvinn", *FARM, heading_deg=0.0)
    drive(vehicle, 1.0, 3.0, 5.0)
    assert abs(vehicle.drive.yaw_rate_rps) == pytest.approx(0.6)
    assert math.isfinite(vehicle.true_pose.theta)


def test_the_camera_renders_a_jpeg_frame():
    vehicle = SimVehicle("Arvaker", *FARM, heading_deg=0.0)
    jpeg = vehicle.camera.frame_jpeg("2026-12-13 11:30:00Z")
    image = Image.open(io.BytesIO(jpeg))
    assert image.format == "JPEG" and image.size == (320, 240)


def test_a_halt_brakes_the_robot_harder_than_it_slows_down_while_driving():
    """A cancelled task or a Stop: from 2.5 m/s to standing in under 1.6 s (2 m/s²);
    slowing to a lower speed keeps the drive's gentle 0.8 m/s²."""
    from agents.cli import robot_limits

    robot = SimVehicle("Alsvinn", *FARM, heading_deg=90.0, limits=robot_limits(2.5))
    drive(robot, 2.5, 0.0, 6.0)
    assert robot.speed_mps == pytest.approx(2.5, abs=1e-3)
    start = robot.odometer_m
    drive(robot, 0.0, 0.0, 1.6)
    assert robot.speed_mps < 0.05 and robot.odometer_m - start < 2.0
    drive(robot, 2.5, 0.0, 6.0)
    drive(robot, 1.0, 0.0, 1.6)
    assert robot.speed_mps > 1.1  # 0.8 m/s² for 1.6 s: not yet down to 1.0
