"""ROS messages as plain objects with the fields the adapter reads (no rospy here)."""

from __future__ import annotations

import math
from types import SimpleNamespace as Msg

from agents.ros.convert import quaternion_from_yaw

NAN = float("nan")


def header(stamp_s: float = 0.0, frame_id: str = "") -> Msg:
    secs = int(stamp_s)
    return Msg(stamp=Msg(secs=secs, nsecs=int((stamp_s - secs) * 1e9)), frame_id=frame_id)


def navsatfix(
    lat: float, lon: float, status: int = 2, sigma_m: float = 0.02, stamp_s: float = 0.0
) -> Msg:
    s2 = sigma_m * sigma_m
    return Msg(
        header=header(stamp_s, "gps_link"),
        latitude=lat,
        longitude=lon,
        status=Msg(status=status),
        position_covariance=[s2, 0, 0, 0, s2, 0, 0, 0, 4 * s2],
        position_covariance_type=2,
    )


def quaternion(yaw_rad: float) -> Msg:
    x, y, z, w = quaternion_from_yaw(yaw_rad)
    return Msg(x=x, y=y, z=z, w=w)


def imu(yaw_rad: float, stamp_s: float = 0.0, covariance0: float = 1e-4) -> Msg:
    return Msg(
        header=header(stamp_s, "imu_link"),
        orientation=quaternion(yaw_rad),
        orientation_covariance=[covariance0, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4],
    )


def odometry(speed: float, yaw_rate: float, yaw_rad: float = 0.0, stamp_s: float = 0.0) -> Msg:
    return Msg(
        header=header(stamp_s, "odom"),
        pose=Msg(pose=Msg(orientation=quaternion(yaw_rad))),
        twist=Msg(twist=Msg(linear=Msg(x=speed), angular=Msg(z=yaw_rate))),
    )


def battery(percentage: float, charge: float = NAN, capacity: float = NAN, status: int = 2) -> Msg:
    return Msg(percentage=percentage, charge=charge, capacity=capacity, power_supply_status=status)


def compressed_image(data: bytes, fmt: str = "jpeg") -> Msg:
    return Msg(header=header(), format=fmt, data=data)


def east_yaw() -> float:
    return 0.0


def north_yaw() -> float:
    return math.pi / 2
