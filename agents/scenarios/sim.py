"""Shared pieces of the scenarios: the farm, sensor noise, and the per-step record."""

import math
from dataclasses import dataclass

import numpy as np

from agents.control.kinematics import Pose
from agents.control.reference import LeaderState
from agents.geo import UtmFrame, wrap_angle

# NIBIO Apelsvoll, where the paper's field test was driven.
APELSVOLL_LAT, APELSVOLL_LON = 60.8707, 10.6108
CONTROL_DT_S = 0.1  # the leader streams its pose at 10 Hz; the follower acts on each


def farm_origin() -> tuple[float, float]:
    """The field's corner in UTM metres (zone 32, as pyproj picks it)."""
    return UtmFrame.around(APELSVOLL_LAT, APELSVOLL_LON).to_xy(APELSVOLL_LAT, APELSVOLL_LON)


@dataclass
class Noise:
    """What the vehicles' sensors get wrong, per sample (RTK GNSS with a heading).

    White noise: a real RTK error wanders slowly, which a follower cannot
    see either way; white noise is the harder case for a derivative term.
    """

    position_m: float = 0.02  # each axis
    heading_rad: float = math.radians(0.3)  # dual-antenna GNSS heading
    speed_mps: float = 0.02
    yaw_rate_rps: float = 0.005  # gyro

    def leader(self, rng: np.random.Generator, truth: LeaderState) -> LeaderState:
        e = rng.normal(size=5)
        return LeaderState(
            float(truth.x + self.position_m * e[0]),
            float(truth.y + self.position_m * e[1]),
            wrap_angle(float(truth.theta + self.heading_rad * e[2])),
            float(truth.v + self.speed_mps * e[3]),
            float(truth.omega + self.yaw_rate_rps * e[4]),
        )

    def robot(self, rng: np.random.Generator, truth: Pose) -> Pose:
        e = rng.normal(size=3)
        return Pose(
            float(truth.x + self.position_m * e[0]),
            float(truth.y + self.position_m * e[1]),
            wrap_angle(float(truth.theta + self.heading_rad * e[2])),
        )
