"""The agents' hardware interface on top of a ROS robot's topics, without importing ROS.

`RosSensors` keeps the newest NavSatFix, heading (Imu or Odometry), Odometry
and BatteryState, each with its arrival time; `agents.ros.bridge` feeds it
from rospy callbacks, tests feed it plain objects. Safety lives here, at the
ROS edge: a NaN or out-of-range fix is dropped on arrival (it never replaces a
good one), a source that falls silent makes the fix "stale" (never used for
control), and `CmdVelPublisher` sends zero velocity whenever a source is
silent or the agent's own command is old, whatever the behaviour asked for.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agents.control.kinematics import clamp
from agents.geo import distance_m
from agents.hardware.interface import (
    FIX_NONE,
    FIX_STALE,
    NO_FIX,
    Battery,
    Camera,
    Drive,
    Fix,
    PoseSource,
)
from agents.ros.config import RosConfig
from agents.ros.convert import (
    battery_pct,
    compass_from_yaw,
    finite,
    fix_quality,
    horizontal_sigma_m,
    valid_latlon,
    yaw_from_quaternion,
)

log = logging.getLogger("agents.ros")

POWER_SUPPLY_CHARGING = 1  # sensor_msgs/BatteryState.POWER_SUPPLY_STATUS_CHARGING
POWER_SUPPLY_FULL = 4
SPEED_BASELINE_S = 0.4  # speed from fixes (no odometry) is measured over at least this


@dataclass
class Reading:
    """One source's newest accepted value and when it arrived (monotonic seconds)."""

    value: Any = None
    at: float | None = None
    received: int = 0
    rejected: int = 0

    def age_s(self, now: float) -> float:
        return math.inf if self.at is None else now - self.at


@dataclass(frozen=True)
class Position:
    lat: float
    lon: float
    quality: str


@dataclass(frozen=True)
class Motion:
    speed_mps: float
    yaw_rate_rps: float


def stamp_s(header: Any) -> float:
    """A std_msgs/Header stamp in seconds (0.0 when the driver left it unset)."""
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return 0.0
    return float(getattr(stamp, "secs", 0)) + float(getattr(stamp, "nsecs", 0)) * 1e-9


class RosSensors:
    """The newest usable reading of every subscribed topic, safe to read from any thread."""

    def __init__(
        self,
        config: RosConfig,
        now: Callable[[], float] = time.monotonic,
        ros_now: Callable[[], float] = time.time,
    ) -> None:
        self.config = config
        self._now = now
        self._ros_now = ros_now  # the clock header stamps are in (rospy.get_time)
        self._lock = threading.Lock()
        self.position = Reading()
        self.heading = Reading()  # compass degrees
        self.odometry = Reading()  # Motion
        self.battery = Reading()  # percent and charging flag
        self.camera = Reading()  # JPEG bytes
        self._recent: deque[tuple[float, Position]] = deque()  # earlier fixes, for speed
        self._frames_warned: set[str] = set()

    # --- callbacks (rospy's threads) --------------------------------------------------

    def on_fix(self, msg: Any) -> None:
        lat, lon = float(msg.latitude), float(msg.longitude)
        if not valid_latlon(lat, lon):
            self._reject(self.position, "fix", f"no position (lat {lat}, lon {lon})")
            return
        if not self._fresh_stamp(msg, "fix"):
            return
        self._check_frame(msg, self.config.frames.gnss)
        sigma = horizontal_sigma_m(list(msg.position_covariance), int(msg.position_covariance_type))
        quality = fix_quality(int(msg.status.status), sigma, self.config.gnss)
        with self._lock:
            self._keep_speed_baseline()
            self._accept(self.position, Position(lat, lon, quality))

    def _keep_speed_baseline(self) -> None:
        """Keep the last second or two of fixes: speed is measured over at least
        SPEED_BASELINE_S, since 2 cm of noise over 0.1 s would read as 0.3 m/s."""
        current, at = self.position.value, self.position.at
        if current is None or at is None:
            return
        self._recent.append((at, current))
        while self._recent and at - self._recent[0][0] > 4 * SPEED_BASELINE_S:
            self._recent.popleft()

    def on_imu(self, msg: Any) -> None:
        q = msg.orientation
        covariance = list(msg.orientation_covariance)
        # REP 145: orientation_covariance[0] == -1 means "this IMU gives no orientation".
        yaw = (
            None if covariance and covariance[0] == -1 else yaw_from_quaternion(q.x, q.y, q.z, q.w)
        )
        self._take_heading(msg, yaw, self.config.frames.imu)

    def on_heading_odometry(self, msg: Any) -> None:
        q = msg.pose.pose.orientation
        self._take_heading(msg, yaw_from_quaternion(q.x, q.y, q.z, q.w), self.config.frames.odom)

    def on_odometry(self, msg: Any) -> None:
        speed, yaw_rate = float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z)
        if not finite(speed, yaw_rate):
            self._reject(self.odometry, "odometry", f"speed {speed} yaw rate {yaw_rate}")
            return
        if not self._fresh_stamp(msg, "odometry"):
            return
        self._check_frame(msg, self.config.frames.odom)
        with self._lock:
            self._accept(self.odometry, Motion(speed, yaw_rate))

    def on_battery(self, msg: Any) -> None:
        pct = battery_pct(float(msg.percentage), float(msg.charge), float(msg.capacity))
        if pct is None:
            self._reject(self.battery, "battery", f"percentage {msg.percentage}")
            return
        charging = int(msg.power_supply_status) in (POWER_SUPPLY_CHARGING, POWER_SUPPLY_FULL)
        with self._lock:
            self._accept(self.battery, (pct, charging))

    def on_camera(self, msg: Any) -> None:
        if "jpeg" not in str(msg.format).lower() and "jpg" not in str(msg.format).lower():
            self._reject(self.camera, "camera", f"format {msg.format!r} is not JPEG")
            return
        with self._lock:
            self._accept(self.camera, bytes(msg.data))

    def _take_heading(self, msg: Any, yaw: float | None, frame: str) -> None:
        if yaw is None:
            self._reject(self.heading, "heading", "no orientation (NaN, zero or unset)")
            return
        if not self._fresh_stamp(msg, "heading"):
            return
        self._check_frame(msg, frame)
        frames = self.config.frames
        heading = compass_from_yaw(yaw, frames.yaw_convention, frames.yaw_offset_deg)
        with self._lock:
            self._accept(self.heading, heading)

    def _accept(self, reading: Reading, value: Any) -> None:
        reading.value, reading.at = value, self._now()
        reading.received += 1

    def _reject(self, reading: Reading, what: str, detail: str) -> None:
        with self._lock:
            reading.rejected += 1
            first = reading.rejected == 1
        (log.warning if first else log.debug)("ROS %s message dropped: %s", what, detail)

    def _fresh_stamp(self, msg: Any, what: str) -> bool:
        """A message stamped long ago (a latched or replayed one) must not look fresh."""
        stamp = stamp_s(getattr(msg, "header", None))
        late_s = self._ros_now() - stamp
        if stamp == 0.0 or late_s <= self.config.timeouts.stamp_tolerance_s:
            return True
        reading = {"fix": self.position, "heading": self.heading, "odometry": self.odometry}[what]
        self._reject(reading, what, f"stamped {late_s:.1f} s ago (a latched or replayed message?)")
        return False

    def _check_frame(self, msg: Any, expected: str) -> None:
        frame = str(getattr(getattr(msg, "header", None), "frame_id", "") or "")
        if frame and expected and frame.lstrip("/") != expected.lstrip("/"):
            if frame not in self._frames_warned:
                self._frames_warned.add(frame)
                log.warning("ROS message in frame %r where the config expects %r", frame, expected)

    # --- what the agent reads ---------------------------------------------------------

    def silent_sources(self) -> list[str]:
        """The sources that stopped arriving (or never came): each one holds the robot."""
        timeouts, now = self.config.timeouts, self._now()
        silent = []
        with self._lock:
            if self.position.age_s(now) > timeouts.fix_s:
                silent.append("fix")
            if self.heading.age_s(now) > timeouts.heading_s:
                silent.append("heading")
            if self.config.topics.odometry and self.odometry.age_s(now) > timeouts.odometry_s:
                silent.append("odometry")
        return silent

    def fix(self) -> Fix:
        silent = self.silent_sources()
        now = self._now()
        with self._lock:
            position = self.position.value
            if position is None:
                return NO_FIX
            age_s = self.position.age_s(now)
            heading = None if "heading" in silent else self.heading.value
            speed = self._speed_mps(silent)
        quality = FIX_STALE if silent and position.quality != FIX_NONE else position.quality
        return Fix(position.lat, position.lon, heading, speed, quality, age_s)

    def _speed_mps(self, silent: list[str]) -> float | None:
        """From odometry when there is one, else from the last two fixes."""
        if self.config.topics.odometry:
            motion = self.odometry.value
            return None if motion is None or "odometry" in silent else abs(motion.speed_mps)
        current, at = self.position.value, self.position.at
        if current is None or at is None:
            return None
        for then, earlier in reversed(self._recent):
            if at - then >= SPEED_BASELINE_S:
                return distance_m(earlier.lat, earlier.lon, current.lat, current.lon) / (at - then)
        return None

    def yaw_rate_rps(self) -> float | None:
        with self._lock:
            motion = self.odometry.value
            fresh = self.odometry.age_s(self._now()) <= self.config.timeouts.odometry_s
        return motion.yaw_rate_rps if motion is not None and fresh else None

    def battery_reading(self) -> tuple[float, bool] | None:
        """(percent, charging); an old reading keeps its level but no longer says charging."""
        with self._lock:
            if self.battery.value is None:
                return None
            pct, charging = self.battery.value
            fresh = self.battery.age_s(self._now()) <= self.config.timeouts.battery_s
        return float(pct), bool(charging and fresh)

    def camera_jpeg(self) -> bytes | None:
        with self._lock:
            return self.camera.value  # type: ignore[no-any-return]

    def counts(self) -> dict[str, dict[str, int]]:
        with self._lock:
            return {
                name: {"received": r.received, "rejected": r.rejected}
                for name, r in (
                    ("fix", self.position),
                    ("heading", self.heading),
                    ("odometry", self.odometry),
                    ("battery", self.battery),
                    ("camera", self.camera),
                )
            }


class RosPose:
    def __init__(self, sensors: RosSensors) -> None:
        self._sensors = sensors

    def fix(self) -> Fix:
        return self._sensors.fix()


class RosDrive:
    """Takes (u, r) from the behaviour; `cmd_vel()` is what may actually go out now."""

    def __init__(
        self, sensors: RosSensors, config: RosConfig, now: Callable[[], float] = time.monotonic
    ) -> None:
        self._sensors = sensors
        self._limits = config.limits
        self._command_s = config.timeouts.command_s
        self._now = now
        self._lock = threading.Lock()
        self._u, self._r, self._at = 0.0, 0.0, -math.inf

    def command(self, u_mps: float, r_rps: float) -> None:
        limits = self._limits
        if not finite(u_mps, r_rps):
            u_mps = r_rps = 0.0  # a NaN from a controller must never reach the motors
        u = clamp(u_mps, -limits.max_reverse_mps, limits.max_speed_mps)
        r = clamp(r_rps, -limits.max_yaw_rate_rps, limits.max_yaw_rate_rps)
        with self._lock:
            self._u, self._r, self._at = u, r, self._now()

    @property
    def yaw_rate_rps(self) -> float:
        measured = self._sensors.yaw_rate_rps()
        if measured is not None:
            return measured
        with self._lock:
            return self._r

    def cmd_vel(self) -> tuple[float, float, str]:
        """(u, r, why held): zero with a reason when a source or the agent fell silent."""
        silent = self._sensors.silent_sources()
        if silent:
            return 0.0, 0.0, f"no {' or '.join(silent)} from the robot"
        with self._lock:
            u, r, at = self._u, self._r, self._at
        if self._now() - at > self._command_s:
            return 0.0, 0.0, "no command from the agent"
        return u, r, ""


class RosBattery:
    def __init__(self, sensors: RosSensors, config: RosConfig) -> None:
        self._sensors = sensors
        self._unknown_pct = config.battery.unknown_pct
        self._plugged = False

    def level_pct(self) -> float:
        reading = self._sensors.battery_reading()
        return self._unknown_pct if reading is None else reading[0]

    @property
    def plugged(self) -> bool:
        reading = self._sensors.battery_reading()
        return self._plugged or (reading is not None and reading[1])

    def set_plugged(self, plugged: bool) -> None:
        self._plugged = plugged


class RosCamera:
    def __init__(self, sensors: RosSensors) -> None:
        self._sensors = sensors

    def frame_jpeg(self, caption: str) -> bytes:
        return self._sensors.camera_jpeg() or b""


class RosHardware:
    """The Hardware protocol for a ROS robot; time passes on the robot, so `step` does nothing."""

    def __init__(
        self,
        config: RosConfig,
        now: Callable[[], float] = time.monotonic,
        ros_now: Callable[[], float] = time.time,
    ) -> None:
        self.config = config
        self.sensors = RosSensors(config, now, ros_now)
        self.ros_drive = RosDrive(self.sensors, config, now)
        # Typed as the interface, because that is all a behaviour may use.
        self.pose: PoseSource = RosPose(self.sensors)
        self.drive: Drive = self.ros_drive
        self.battery: Battery = RosBattery(self.sensors, config)
        self.camera: Camera = RosCamera(self.sensors)

    def step(self, dt_s: float) -> None:
        pass

    def holding_reason(self) -> str:
        """Why the ROS edge holds the robot still right now ("" when it does not)."""
        return self.ros_drive.cmd_vel()[2]


class CmdVelPublisher:
    """Sends the drive's Twist at a fixed rate, so base controllers with a
    cmd_vel timeout keep moving and a silent sensor stops the robot within one period."""

    def __init__(
        self, drive: RosDrive, publish: Callable[[float, float], None], rate_hz: float
    ) -> None:
        self._drive = drive
        self._publish = publish
        self.period_s = 1.0 / rate_hz
        self.published = 0
        self.zeros_forced = 0
        self.held_reason = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cmd_vel", daemon=True)

    def start(self) -> CmdVelPublisher:
        self._thread.start()
        return self

    def publish_once(self) -> tuple[float, float]:
        u, r, why = self._drive.cmd_vel()
        if why != self.held_reason:
            if why:
                log.warning("holding the robot still: %s", why)
            else:
                log.info("robot released: sources and commands are fresh")
            self.held_reason = why
        if why:
            self.zeros_forced += 1
        self._publish(u, r)
        self.published += 1
        return u, r

    def _run(self) -> None:
        next_at = time.monotonic()
        while not self._stop.is_set():
            try:
                self.publish_once()
            except Exception:  # a ROS hiccup must not end the safety loop
                log.exception("publishing cmd_vel failed")
            next_at += self.period_s
            self._stop.wait(max(0.0, next_at - time.monotonic()))

    def stop(self) -> None:
        """Stop the loop and leave the robot with a zero command."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for _ in range(3):
            self._publish(0.0, 0.0)
