"""The adapter's config file: topic names, frames, rates, timeouts and GNSS rules.

TOML or JSON (both read by the standard library, so a robot computer needs no
YAML package). Every key has a default that suits a typical ROS robot
(/gps/fix, /imu/data, /odom, /battery_state, /cmd_vel); a wrong key or value
fails at start with a message that names it.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from agents.control import kinematics

HEADING_TYPES = ("imu", "odometry")
YAW_CONVENTIONS = ("enu", "ned")


class ConfigError(ValueError):
    """A config file the adapter cannot use; the message names the key."""


@dataclass(frozen=True)
class Topics:
    fix: str = "/gps/fix"  # sensor_msgs/NavSatFix
    heading: str = "/imu/data"  # sensor_msgs/Imu or nav_msgs/Odometry, see heading_type
    heading_type: str = "imu"
    odometry: str = "/odom"  # nav_msgs/Odometry for speed and yaw rate; "" = none
    battery: str = "/battery_state"  # sensor_msgs/BatteryState; "" = none
    cmd_vel: str = "/cmd_vel"  # geometry_msgs/Twist, published
    camera: str = ""  # sensor_msgs/CompressedImage (JPEG); "" = none


@dataclass(frozen=True)
class Frames:
    """frame_ids the robot's messages should carry; a mismatch is logged once."""

    base: str = "base_link"
    odom: str = "odom"
    gnss: str = "gps_link"
    imu: str = "imu_link"
    # How the heading source's yaw is measured: "enu" (REP 103: 0 = east,
    # counter-clockwise) or "ned" (0 = north, clockwise, like a compass).
    yaw_convention: str = "enu"
    yaw_offset_deg: float = 0.0  # added to the robot's heading: an IMU mounted askew


@dataclass(frozen=True)
class Rates:
    cmd_vel_hz: float = 20.0  # Twist published this often, zero or not
    # The simulated robot's publication rates (the adapter takes whatever comes).
    fix_hz: float = 10.0
    heading_hz: float = 20.0
    odometry_hz: float = 20.0
    battery_hz: float = 1.0


@dataclass(frozen=True)
class Timeouts:
    """Seconds after which a source counts as silent and the robot is held still."""

    fix_s: float = 0.5
    heading_s: float = 0.5
    odometry_s: float = 0.5
    battery_s: float = 10.0  # an older BatteryState keeps its level, no longer "charging"
    command_s: float = 0.5  # the agent's own command: a hung agent loop stops the robot
    stamp_tolerance_s: float = 1.0  # a header stamp older than this on arrival is stale


@dataclass(frozen=True)
class Gnss:
    # NavSatStatus: -1 no fix, 0 fix, 1 SBAS, 2 GBAS. Most RTK drivers report an
    # RTK solution as GBAS_FIX (2); below it the fix is reported, never steered by.
    rtk_min_status: int = 2
    max_sigma_m: float = 0.10  # a larger horizontal sigma (from the covariance) is float


@dataclass(frozen=True)
class Limits:
    """The robot's own limits: cmd_vel is clamped to them, controllers plan within them."""

    max_speed_mps: float = 1.8
    max_reverse_mps: float = 0.9
    max_yaw_rate_rps: float = 0.6
    max_accel_mps2: float = 0.8
    lag_s: float = 0.25  # how slowly the base follows a command (first-order time constant)


@dataclass(frozen=True)
class BatteryRules:
    unknown_pct: float = 100.0  # reported while no BatteryState has arrived


@dataclass(frozen=True)
class RosConfig:
    node_name: str = "fleet_adapter"
    topics: Topics = field(default_factory=Topics)
    frames: Frames = field(default_factory=Frames)
    rates: Rates = field(default_factory=Rates)
    timeouts: Timeouts = field(default_factory=Timeouts)
    gnss: Gnss = field(default_factory=Gnss)
    limits: Limits = field(default_factory=Limits)
    battery: BatteryRules = field(default_factory=BatteryRules)


SECTIONS: dict[str, type] = {
    "topics": Topics,
    "frames": Frames,
    "rates": Rates,
    "timeouts": Timeouts,
    "gnss": Gnss,
    "limits": Limits,
    "battery": BatteryRules,
}


def load_config(path: str | Path) -> RosConfig:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        raw = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if path.suffix == ".json" else "TOML"
        raise ConfigError(f"{path}: not valid {kind}: {exc}") from None
    try:
        return config_from_dict(raw)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def config_from_dict(raw: Any) -> RosConfig:
    if not isinstance(raw, dict):
        raise ConfigError("the top level must be a table of sections")
    unknown = set(raw) - set(SECTIONS) - {"node_name"}
    if unknown:
        raise ConfigError(f"unknown section {sorted(unknown)[0]!r}")
    parts = {name: _section(name, cls, raw.get(name, {})) for name, cls in SECTIONS.items()}
    node_name = raw.get("node_name", RosConfig.node_name)
    if not isinstance(node_name, str) or not node_name:
        raise ConfigError("node_name must be a non-empty string")
    config = RosConfig(node_name=node_name, **parts)
    _check(config)
    return config


def _section(name: str, cls: type, raw: Any) -> Any:
    if not isinstance(raw, dict):
        raise ConfigError(f"[{name}] must be a table")
    known = {f.name: f for f in fields(cls)}
    values: dict[str, Any] = {}
    for key, value in raw.items():
        if key not in known:
            raise ConfigError(f"unknown key {name}.{key}")
        default = getattr(cls(), key)
        values[key] = _typed(f"{name}.{key}", value, type(default))
    return cls(**values)


def _typed(where: str, value: Any, kind: type) -> Any:
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be a whole number")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a number")
    return float(value)


def _check(config: RosConfig) -> None:
    if config.topics.heading_type not in HEADING_TYPES:
        raise ConfigError(f"topics.heading_type must be one of {', '.join(HEADING_TYPES)}")
    if config.frames.yaw_convention not in YAW_CONVENTIONS:
        raise ConfigError(f"frames.yaw_convention must be one of {', '.join(YAW_CONVENTIONS)}")
    for name in ("fix", "heading", "cmd_vel"):
        if not getattr(config.topics, name):
            raise ConfigError(f"topics.{name} is required")
    for section in ("rates", "timeouts", "limits"):
        for f in fields(getattr(config, section)):
            if getattr(getattr(config, section), f.name) <= 0:
                raise ConfigError(f"{section}.{f.name} must be positive")
    if config.gnss.max_sigma_m <= 0:
        raise ConfigError("gnss.max_sigma_m must be positive")
    if not 0.0 <= config.battery.unknown_pct <= 100.0:
        raise ConfigError("battery.unknown_pct must be between 0 and 100")


def kinematic_limits(config: RosConfig) -> kinematics.Limits:
    """The robot's limits as the controllers (and the simulated robot's body) take them."""
    limits = config.limits
    return kinematics.Limits(
        max_speed_mps=limits.max_speed_mps,
        max_accel_mps2=limits.max_accel_mps2,
        max_yaw_rate_rps=limits.max_yaw_rate_rps,
        lag_s=limits.lag_s,
    )
