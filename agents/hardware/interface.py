"""What a behaviour may ask of a vehicle's hardware, whatever implements it.

A pose source gives GNSS fixes in the sensor's own terms (lat/lon, compass
heading); a drive takes the paper's (u, r): linear velocity in m/s and angular
velocity in rad/s, CCW positive; a battery reports percent and whether a
cable is plugged; a camera gives a JPEG frame. The simulator in
agents.hardware.sim implements all four; agents.hardware.nmea is a real pose
source.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

# Fix qualities, in the farmer's words. Only "rtk" (and the simulator's
# RTK-like fix) may steer a vehicle; everything else is reported, never used.
FIX_RTK = "rtk"
FIX_FLOAT = "float"
FIX_GNSS = "gnss"
FIX_NONE = "none"
FIX_STALE = "stale"


@dataclass(frozen=True)
class Fix:
    lat: float | None
    lon: float | None
    heading_deg: float | None
    speed_mps: float | None
    quality: str
    age_s: float = 0.0

    @property
    def usable_for_control(self) -> bool:
        return (
            self.quality == FIX_RTK
            and self.lat is not None
            and self.lon is not None
            and self.heading_deg is not None
        )


NO_FIX = Fix(None, None, None, None, FIX_NONE, float("inf"))


class PoseSource(Protocol):
    def fix(self) -> Fix: ...


class Drive(Protocol):
    def command(self, u_mps: float, r_rps: float) -> None: ...

    @property
    def yaw_rate_rps(self) -> float: ...


class Battery(Protocol):
    def level_pct(self) -> float: ...

    @property
    def plugged(self) -> bool: ...

    def set_plugged(self, plugged: bool) -> None: ...


class Camera(Protocol):
    def frame_jpeg(self, caption: str) -> bytes: ...


class Hardware(Protocol):
    """Everything one vehicle has; `step` lets simulated time pass."""

    pose: PoseSource
    drive: Drive
    battery: Battery
    camera: Camera

    def step(self, dt_s: float) -> None: ...
