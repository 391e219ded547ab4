"""A simulated ROS robot node: Twist in, NavSatFix, Imu/Odometry and BatteryState out.

Topics, frames and rates come from the same config file as the adapter's, so
the two meet without remapping. For tests and demos it can be told to fall
silent like a crashed driver: SIGUSR1 stops every publication (the node keeps
listening to cmd_vel), SIGUSR2 resumes them. SIGHUP toggles a GNSS driver that
lost its fix: NavSatFix keeps coming, with NaN latitude and longitude and
STATUS_NO_FIX. With `--log FILE` it writes one JSON line per Twist received and
per event, with wall-clock times, so a test can measure how soon the adapter
sent zero velocity.
"""

from __future__ import annotations

import json
import logging
import math
import signal
import threading
import time
from typing import IO, Any

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, Imu, NavSatFix, NavSatStatus

from agents.geo import compass_to_theta
from agents.ros.config import RosConfig, kinematic_limits
from agents.ros.convert import quaternion_from_yaw
from agents.ros.sim_model import SimRobotModel

log = logging.getLogger("agents.ros.sim")

STEP_HZ = 50.0
RTK_SIGMA_M = 0.02


class SimRobotNode:
    def __init__(self, config: RosConfig, model: SimRobotModel, log_file: IO[str] | None) -> None:
        self.config = config
        self.model = model
        self.muted = False
        self.nan_fix = False
        self._log_file = log_file
        self._log_lock = threading.Lock()
        self._model_lock = threading.Lock()
        self._stop = threading.Event()
        topics = config.topics
        self._fix = rospy.Publisher(topics.fix, NavSatFix, queue_size=5)
        self._heading_is_imu = topics.heading_type == "imu"
        heading_type = Imu if self._heading_is_imu else Odometry
        self._heading = rospy.Publisher(topics.heading, heading_type, queue_size=5)
        self._odom = (
            rospy.Publisher(topics.odometry, Odometry, queue_size=5) if topics.odometry else None
        )
        self._battery = (
            rospy.Publisher(topics.battery, BatteryState, queue_size=1) if topics.battery else None
        )
        rospy.Subscriber(topics.cmd_vel, Twist, self._on_twist, queue_size=5)

    # --- in -------------------------------------------------------------------------

    def _on_twist(self, msg: Any) -> None:
        u, r = float(msg.linear.x), float(msg.angular.z)
        with self._model_lock:
            self.model.on_twist(u, r, time.monotonic())
        self.record({"cmd": [round(u, 4), round(r, 4)]})

    def record(self, entry: dict[str, Any]) -> None:
        if self._log_file is None:
            return
        with self._log_lock:
            self._log_file.write(json.dumps({"t": time.time(), **entry}) + "\n")
            self._log_file.flush()

    def set_muted(self, muted: bool) -> None:
        self.muted = muted
        self.record({"event": "muted" if muted else "unmuted"})
        log.warning("publications %s", "stopped" if muted else "resumed")

    def toggle_nan_fix(self) -> None:
        self.nan_fix = not self.nan_fix
        self.record({"event": "nan_fix" if self.nan_fix else "good_fix"})
        log.warning("NavSatFix %s", "lost: NaN" if self.nan_fix else "back")

    # --- out ------------------------------------------------------------------------

    def run(self) -> None:
        rates = self.config.rates
        due = dict.fromkeys(("fix", "heading", "odometry", "battery"), 0.0)
        periods = {
            "fix": 1.0 / rates.fix_hz,
            "heading": 1.0 / rates.heading_hz,
            "odometry": 1.0 / rates.odometry_hz,
            "battery": 1.0 / rates.battery_hz,
        }
        last = time.monotonic()
        while not self._stop.is_set() and not rospy.is_shutdown():
            now = time.monotonic()
            with self._model_lock:
                self.model.step(now - last, now)
            last = now
            for name, at in due.items():
                if now >= at:
                    due[name] = now + periods[name]
                    if not self.muted:
                        self._publish(name)
            self._stop.wait(1.0 / STEP_HZ)

    def stop(self) -> None:
        self._stop.set()

    def _publish(self, name: str) -> None:
        with self._model_lock:
            if name == "fix":
                self._fix.publish(self._navsatfix())
            elif name == "heading":
                self._heading.publish(self._imu() if self._heading_is_imu else self._odometry())
            elif name == "odometry" and self._odom is not None:
                self._odom.publish(self._odometry())
            elif name == "battery" and self._battery is not None:
                self._battery.publish(self._battery_state())

    def _header(self, msg: Any, frame: str) -> Any:
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = frame
        return msg

    def _navsatfix(self) -> NavSatFix:
        msg = self._header(NavSatFix(), self.config.frames.gnss)
        msg.altitude = 250.0
        msg.status.service = NavSatStatus.SERVICE_GPS
        if self.nan_fix:  # how GNSS drivers say "no fix": NaN position, STATUS_NO_FIX
            msg.latitude = msg.longitude = msg.altitude = float("nan")
            msg.status.status = NavSatStatus.STATUS_NO_FIX
            msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
            return msg
        msg.latitude, msg.longitude = self.model.latlon()
        msg.status.status = NavSatStatus.STATUS_GBAS_FIX  # what RTK drivers report
        sigma2 = RTK_SIGMA_M**2
        msg.position_covariance = [sigma2, 0, 0, 0, sigma2, 0, 0, 0, 4 * sigma2]
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
        return msg

    def _yaw(self) -> float:
        """The robot's yaw in the configured convention, without the mounting offset."""
        frames = self.config.frames
        heading = (self.model.heading_deg - frames.yaw_offset_deg) % 360.0
        if frames.yaw_convention == "ned":
            return math.radians(heading)
        return compass_to_theta(heading)

    def _imu(self) -> Imu:
        msg = self._header(Imu(), self.config.frames.imu)
        q = quaternion_from_yaw(self._yaw())
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = q
        msg.orientation_covariance = [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]
        msg.angular_velocity.z = self.model.yaw_rate_rps
        msg.linear_acceleration.z = 9.81
        return msg

    def _odometry(self) -> Odometry:
        msg = self._header(Odometry(), self.config.frames.odom)
        msg.child_frame_id = self.config.frames.base
        msg.pose.pose.position.x, msg.pose.pose.position.y = self.model.odom_xy()
        q = quaternion_from_yaw(self._yaw())
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        msg.twist.twist.linear.x = self.model.speed_mps
        msg.twist.twist.angular.z = self.model.yaw_rate_rps
        return msg

    def _battery_state(self) -> BatteryState:
        msg = self._header(BatteryState(), self.config.frames.base)
        msg.percentage = self.model.battery_pct / 100.0
        msg.voltage = 48.0
        msg.charge, msg.capacity = float("nan"), float("nan")
        msg.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
        msg.present = True
        return msg


def run_sim_robot(
    config: RosConfig,
    lat: float,
    lon: float,
    heading_deg: float,
    battery_pct: float = 100.0,
    noise_m: float = RTK_SIGMA_M,
    log_path: str | None = None,
    argv: list[str] | None = None,
) -> None:
    """Run the node until SIGINT/SIGTERM."""
    rospy.init_node("sim_robot", argv=argv, disable_signals=True)
    model = SimRobotModel(
        lat, lon, heading_deg, kinematic_limits(config), battery_pct, noise_m=noise_m
    )
    log_file = open(log_path, "a", encoding="utf-8") if log_path else None
    node = SimRobotNode(config, model, log_file)
    signal.signal(signal.SIGUSR1, lambda *_: node.set_muted(True))
    signal.signal(signal.SIGUSR2, lambda *_: node.set_muted(False))
    signal.signal(signal.SIGHUP, lambda *_: node.toggle_nan_fix())
    signal.signal(signal.SIGTERM, lambda *_: node.stop())
    signal.signal(signal.SIGINT, lambda *_: node.stop())
    log.info("simulated robot at %.6f, %.6f heading %.0f", lat, lon, heading_deg)
    try:
        node.run()
    finally:
        rospy.signal_shutdown("sim robot stopped")
        if log_file is not None:
            log_file.close()
