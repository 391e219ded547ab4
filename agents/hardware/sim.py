"""A simulated vehicle: differential drive, RTK-like GNSS, battery, camera.

Kinematics come from agents.control.kinematics.DiffDrive (speed, acceleration
and turn-rate limits, first-order actuator lag), in the farm's UTM grid. Time
passes only through `step(dt_s)`, so the simulator runs at whatever speed the
agent's clock runs. Like a real receiver, the GNSS reports TRUE headings
(compass degrees from true north), and the start heading is a true one too: a
behaviour that forgot the meridian convergence would drive visibly askew.
"""

from __future__ import annotations

import io
import math
import random
import threading
from dataclasses import dataclass

from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.geo import UtmFrame
from agents.hardware.interface import FIX_RTK, Fix

RTK_SIGMA_M = 0.02  # a good RTK fix: about 2 cm horizontal
HEADING_SIGMA_DEG = 0.3  # dual-antenna heading


@dataclass
class BatteryModel:
    """Drains with distance and time, charges at a fixed rate while plugged."""

    level: float = 100.0
    drain_pct_per_m: float = 0.02
    drain_pct_per_s: float = 0.002
    charge_pct_per_s: float = 0.5
    plugged_in: bool = False

    def level_pct(self) -> float:
        return self.level

    @property
    def plugged(self) -> bool:
        return self.plugged_in

    def set_plugged(self, plugged: bool) -> None:
        self.plugged_in = plugged

    def step(self, distance_m: float, dt_s: float) -> None:
        if self.plugged_in:
            self.level += self.charge_pct_per_s * dt_s
        else:
            self.level -= self.drain_pct_per_m * distance_m + self.drain_pct_per_s * dt_s
        self.level = min(100.0, max(0.0, self.level))


class SimGnss:
    """An RTK-like fix of the true pose: Gaussian noise of about 2 cm."""

    def __init__(self, vehicle: SimVehicle, sigma_m: float, seed: int | None) -> None:
        self._vehicle = vehicle
        self._sigma_m = sigma_m
        self._rng = random.Random(seed)

    def fix(self) -> Fix:
        pose, u = self._vehicle.true_pose, self._vehicle.speed_mps
        x = pose.x + self._rng.gauss(0.0, self._sigma_m)
        y = pose.y + self._rng.gauss(0.0, self._sigma_m)
        lat, lon = self._vehicle.frame.to_latlon(x, y)
        noise_deg = self._rng.gauss(0.0, HEADING_SIGMA_DEG) if self._sigma_m > 0 else 0.0
        heading = (self._vehicle.frame.true_from_theta(pose.theta, lat, lon) + noise_deg) % 360.0
        return Fix(lat, lon, heading, abs(u), FIX_RTK, 0.0)


class SimDrive:
    def __init__(self, vehicle: SimVehicle) -> None:
        self._vehicle = vehicle

    def command(self, u_mps: float, r_rps: float) -> None:
        self._vehicle.u_cmd, self._vehicle.r_cmd = u_mps, r_rps

    @property
    def yaw_rate_rps(self) -> float:
        return self._vehicle.kinematics.r


class SimCamera:
    """A 320x240 frame with a horizon, the vehicle's name and the time."""

    def __init__(self, name: str) -> None:
        self._name = name

    def frame_jpeg(self, caption: str) -> bytes:
        # Pillow is imported with the first frame: a robot has a camera object but never
        # takes a picture, and Pillow is 3 MB of its memory (docs/agents.md, "Footprint").
        from PIL import Image, ImageDraw

        image = Image.new("RGB", (320, 240), (135, 180, 225))
        draw = ImageDraw.Draw(image)
        draw.rectangle((0, 130, 320, 240), fill=(90, 130, 60))
        draw.text((10, 10), self._name, fill=(0, 0, 0))
        draw.text((10, 28), caption, fill=(0, 0, 0))
        out = io.BytesIO()
        image.save(out, format="JPEG", quality=70)
        return out.getvalue()


class SimVehicle:
    """The whole simulated vehicle: pose, drive, battery and camera."""

    def __init__(
        self,
        name: str,
        lat: float,
        lon: float,
        heading_deg: float,
        limits: Limits | None = None,
        battery: BatteryModel | None = None,
        gnss_sigma_m: float = RTK_SIGMA_M,
        seed: int | None = None,
    ) -> None:
        """`heading_deg` is the true compass heading the vehicle starts with."""
        self.frame = UtmFrame.around(lat, lon)
        x, y = self.frame.to_xy(lat, lon)
        self.limits = limits or Limits()
        theta = self.frame.theta_from_true(heading_deg, lat, lon)
        self.kinematics = DiffDrive(Pose(x, y, theta), self.limits)
        self.u_cmd = 0.0
        self.r_cmd = 0.0
        self.odometer_m = 0.0
        self.battery = battery or BatteryModel()
        self.pose = SimGnss(self, gnss_sigma_m, seed)
        self.drive = SimDrive(self)
        self.camera = SimCamera(name)
        # The agent loop steps the simulator while the m2m and link threads read it.
        self._lock = threading.Lock()

    @property
    def true_pose(self) -> Pose:
        return self.kinematics.pose

    @property
    def speed_mps(self) -> float:
        return float(self.kinematics.u)

    def step(self, dt_s: float) -> None:
        with self._lock:
            before = self.kinematics.pose
            self.kinematics.step(self.u_cmd, self.r_cmd, dt_s)
            after = self.kinematics.pose
            moved_m = math.hypot(after.x - before.x, after.y - before.y)
            self.odometer_m += moved_m
            self.battery.step(moved_m, dt_s)
