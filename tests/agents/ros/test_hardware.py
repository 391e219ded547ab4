"""RosHardware: what the behaviour reads from ROS messages, and safety at the ROS edge."""

from dataclasses import replace

import pytest

from agents.clock import ManualClock
from agents.hardware.interface import FIX_NONE, FIX_RTK, FIX_STALE
from agents.ros.config import RosConfig, Topics
from agents.ros.hardware import CmdVelPublisher, RosHardware
from tests.agents.ros import messages as m

FARM = (60.8707, 10.6108)
WALL = 1_797_000_000.0


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock(wall_start=WALL)


def robot(clock: ManualClock, config: RosConfig | None = None) -> RosHardware:
    return RosHardware(config or RosConfig(), now=clock.now, ros_now=clock.wall)


def feed(hw: RosHardware, lat: float = FARM[0], lon: float = FARM[1], speed: float = 1.0) -> None:
    hw.sensors.on_fix(m.navsatfix(lat, lon))
    hw.sensors.on_imu(m.imu(m.north_yaw()))
    hw.sensors.on_odometry(m.odometry(speed, 0.1))


def test_fresh_rtk_fix_heading_and_odometry_make_a_fix_the_robot_may_steer_by(clock):
    hw = robot(clock)
    feed(hw)
    fix = hw.pose.fix()
    assert fix.usable_for_control and fix.quality == FIX_RTK
    assert (fix.lat, fix.lon) == FARM
    assert fix.heading_deg == pytest.approx(0.0)  # ENU yaw π/2 is north
    assert fix.speed_mps == pytest.approx(1.0)
    assert hw.drive.yaw_rate_rps == pytest.approx(0.1)


def test_a_nan_fix_is_dropped_and_never_replaces_the_good_one(clock):
    hw = robot(clock)
    hw.sensors.on_fix(m.navsatfix(float("nan"), float("nan")))
    assert hw.pose.fix().quality == FIX_NONE and hw.pose.fix().lat is None
    feed(hw)
    hw.sensors.on_fix(m.navsatfix(float("nan"), FARM[1]))
    hw.sensors.on_fix(m.navsatfix(FARM[0], 200.0))
    assert hw.pose.fix().lat == FARM[0] and hw.pose.fix().usable_for_control
    assert hw.sensors.counts()["fix"] == {"received": 1, "rejected": 3}


@pytest.mark.parametrize("silent", ["fix", "heading", "odometry"])
def test_a_source_that_falls_silent_makes_the_fix_stale_and_the_robot_stop(clock, silent):
    hw = robot(clock)
    feed(hw)
    hw.drive.command(1.5, 0.2)
    assert hw.ros_drive.cmd_vel() == (1.5, 0.2, "")
    clock.advance(0.4)
    hw.drive.command(1.5, 0.2)
    if silent != "fix":
        hw.sensors.on_fix(m.navsatfix(*FARM))
    if silent != "heading":
        hw.sensors.on_imu(m.imu(0.0))
    if silent != "odometry":
        hw.sensors.on_odometry(m.odometry(1.0, 0.0))
    clock.advance(0.2)  # the silent one is now 0.6 s old, past its 0.5 s timeout
    fix = hw.pose.fix()
    assert fix.quality == FIX_STALE and not fix.usable_for_control
    assert fix.lat == FARM[0]  # the last position is still reported, for the map
    u, r, why = hw.ros_drive.cmd_vel()
    assert (u, r) == (0.0, 0.0) and silent in why
    assert hw.holding_reason() == why


def test_the_robot_is_released_when_the_sources_return(clock):
    hw = robot(clock)
    feed(hw)
    clock.advance(2.0)
    assert hw.holding_reason()
    feed(hw)
    hw.drive.command(1.0, 0.0)
    assert hw.ros_drive.cmd_vel() == (1.0, 0.0, "") and hw.pose.fix().usable_for_control


def test_a_message_stamped_long_ago_does_not_count_as_fresh(clock):
    hw = robot(clock)
    hw.sensors.on_fix(m.navsatfix(*FARM, stamp_s=WALL - 5.0))  # a latched, old fix
    assert hw.pose.fix().lat is None
    hw.sensors.on_fix(m.navsatfix(*FARM, stamp_s=WALL - 0.1))
    assert hw.pose.fix().lat == FARM[0]


def test_an_imu_without_orientation_gives_no_heading(clock):
    hw = robot(clock)
    hw.sensors.on_fix(m.navsatfix(*FARM))
    hw.sensors.on_odometry(m.odometry(0.0, 0.0))
    hw.sensors.on_imu(m.imu(0.0, covariance0=-1.0))  # REP 145: no orientation estimate
    fix = hw.pose.fix()
    assert fix.heading_deg is None and not fix.usable_for_control


def test_the_heading_can_come_from_odometry_and_speed_from_successive_fixes(clock):
    config = RosConfig(
        topics=Topics(heading="/odometry/filtered", heading_type="odometry", odometry="")
    )
    hw = robot(clock, config)
    hw.sensors.on_fix(m.navsatfix(*FARM))
    for step in range(1, 6):  # 0.11 m north every 0.1 s
        clock.advance(0.1)
        hw.sensors.on_heading_odometry(m.odometry(0.0, 0.0, yaw_rad=0.0))
        hw.sensors.on_fix(m.navsatfix(FARM[0] + step * 1e-6, FARM[1]))
    fix = hw.pose.fix()
    assert fix.heading_deg == pytest.approx(90.0) and fix.usable_for_control
    assert fix.speed_mps == pytest.approx(1.11, abs=0.02)


def test_commands_are_clamped_and_a_nan_or_old_command_means_zero(clock):
    hw = robot(clock)
    feed(hw)
    hw.drive.command(9.0, -3.0)
    assert hw.ros_drive.cmd_vel()[:2] == (1.8, -0.6)
    hw.drive.command(float("nan"), 0.1)
    assert hw.ros_drive.cmd_vel()[:2] == (0.0, 0.0)
    hw.drive.command(1.0, 0.0)
    clock.advance(0.45)
    feed(hw)
    clock.advance(0.1)  # the sensors are fresh, but the agent has said nothing for 0.55 s
    assert hw.ros_drive.cmd_vel() == (0.0, 0.0, "no command from the agent")


def test_the_publisher_sends_zero_while_held_and_counts_it(clock):
    hw = robot(clock)
    sent: list[tuple[float, float]] = []
    publisher = CmdVelPublisher(hw.ros_drive, lambda u, r: sent.append((u, r)), rate_hz=20.0)
    feed(hw)
    hw.drive.command(1.2, 0.0)
    publisher.publish_once()
    clock.advance(1.0)
    publisher.publish_once()
    assert sent == [(1.2, 0.0), (0.0, 0.0)]
    assert publisher.zeros_forced == 1 and "fix" in publisher.held_reason
    publisher.stop()  # never started: it only leaves zero on the topic
    assert sent[-3:] == [(0.0, 0.0)] * 3


def test_battery_is_read_as_percent_and_charging_counts_as_plugged(clock):
    hw = robot(clock)
    assert hw.battery.level_pct() == 100.0  # nothing heard yet: the configured assumption
    hw.sensors.on_battery(m.battery(0.42))
    assert hw.battery.level_pct() == pytest.approx(42.0) and not hw.battery.plugged
    hw.sensors.on_battery(m.battery(0.43, status=1))
    assert hw.battery.plugged
    clock.advance(11.0)  # a charging flag heard long ago says nothing now
    assert not hw.battery.plugged and hw.battery.level_pct() == pytest.approx(43.0)
    hw.sensors.on_battery(m.battery(float("nan")))
    assert hw.battery.level_pct() == pytest.approx(43.0)  # a useless message changes nothing


def test_the_camera_gives_the_latest_jpeg_from_a_compressed_image_topic(clock):
    hw = robot(clock, replace(RosConfig(), topics=Topics(camera="/camera/image/compressed")))
    assert hw.camera.frame_jpeg("now") == b""
    hw.sensors.on_camera(m.compressed_image(b"\xff\xd8jpeg"))
    hw.sensors.on_camera(m.compressed_image(b"raw", fmt="png"))
    assert hw.camera.frame_jpeg("now") == b"\xff\xd8jpeg"
