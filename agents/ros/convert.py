"""ROS message fields <-> the agents' terms, with no ROS import (tested under any Python).

ROS (REP 103) measures yaw in radians counter-clockwise from east in an ENU
frame, which is the paper's θ; the wire speaks compass bearings. Battery
percentage in sensor_msgs/BatteryState is a fraction 0..1; the wire speaks
percent. NavSatFix carries no heading at all, which is why the adapter needs
an Imu or an Odometry beside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from agents.geo import theta_to_compass
from agents.hardware.interface import FIX_FLOAT, FIX_GNSS, FIX_NONE, FIX_RTK
from agents.ros.config import Gnss

STATUS_NO_FIX = -1  # sensor_msgs/NavSatStatus.STATUS_NO_FIX
COVARIANCE_TYPE_UNKNOWN = 0  # sensor_msgs/NavSatFix.COVARIANCE_TYPE_UNKNOWN


def finite(*values: float) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in values)


def valid_latlon(lat: float, lon: float) -> bool:
    """A position that can be used at all: finite and on the globe (NaN is a 'no fix')."""
    return finite(lat, lon) and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0


def horizontal_sigma_m(covariance: Sequence[float], covariance_type: int) -> float | None:
    """The larger of the east and north standard deviations, if the driver knows them."""
    if covariance_type == COVARIANCE_TYPE_UNKNOWN or len(covariance) < 5:
        return None
    east, north = covariance[0], covariance[4]
    if not finite(east, north) or east < 0 or north < 0:
        return None
    return math.sqrt(max(east, north))


def fix_quality(status: int, sigma_m: float | None, rules: Gnss) -> str:
    """NavSatStatus (and the covariance) in the farmer's words: only "rtk" may steer."""
    if status <= STATUS_NO_FIX:
        return FIX_NONE
    if status < rules.rtk_min_status:
        return FIX_GNSS
    if sigma_m is not None and sigma_m > rules.max_sigma_m:
        return FIX_FLOAT  # an RTK status with a float solution's accuracy
    return FIX_RTK


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float | None:
    """Yaw (rotation about z) of a quaternion; None for NaN or an all-zero (unset) one."""
    if not finite(x, y, z, w):
        return None
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-6:
        return None
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a pure rotation about z."""
    return 0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)


def compass_from_yaw(yaw_rad: float, convention: str, offset_deg: float = 0.0) -> float:
    """A heading source's yaw -> compass bearing in degrees [0, 360), plus the mounting offset."""
    if convention == "ned":
        heading = math.degrees(yaw_rad)  # already clockwise from north
    else:
        heading = theta_to_compass(yaw_rad)
    return (heading + offset_deg) % 360.0


def battery_pct(percentage: float, charge_ah: float, capacity_ah: float) -> float | None:
    """BatteryState -> percent [0, 100]; None when the message says nothing usable.

    ROS defines `percentage` as 0..1, but some drivers publish 0..100; a value
    above 1 is taken as percent already. Unknown is NaN, then charge/capacity.
    """
    if finite(percentage) and 0.0 <= percentage <= 100.0:
        return percentage * 100.0 if percentage <= 1.0 else percentage
    if finite(charge_ah, capacity_ah) and capacity_ah > 0.0 and charge_ah >= 0.0:
        return min(100.0, 100.0 * charge_ah / capacity_ah)
    return None
