"""Pieces the behaviours share: the server's config, routes in the farm frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from shapely.geometry import LineString, Point, Polygon
from shapely.ops import substring

from agents.geo import UtmFrame
from agents.m2m import Address, endpoint_address

XY = tuple[float, float]


@dataclass
class RobotConfig:
    """The thresholds the server sends in every answer's `config`."""

    max_speed_mps: float = 1.8
    lease_s: float = 10.0
    battery_low_pct: float = 25.0
    battery_target_pct: float = 90.0
    leader_timeout_s: float = 1.0
    farm_boundary: list[list[float]] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def update(self, config: dict[str, Any] | None) -> bool:
        """Take the server's values; True when the farm boundary changed."""
        if not config:
            return False
        for name in (
            "max_speed_mps",
            "lease_s",
            "battery_low_pct",
            "battery_target_pct",
            "leader_timeout_s",
        ):
            value = config.get(name)
            if isinstance(value, int | float) and math.isfinite(value):
                setattr(self, name, float(value))
        boundary = config.get("farm_boundary")
        changed = boundary != self.farm_boundary
        self.farm_boundary = boundary
        self.extra = config
        return changed


@dataclass(frozen=True)
class StationInfo:
    """Where the charging station is and how to talk to it."""

    name: str
    lat: float
    lon: float
    address: Address | None

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> StationInfo | None:
        lat, lon = (
            params.get("station_lat", params.get("lat")),
            params.get("station_lon", params.get("lon")),
        )
        if lat is None or lon is None:
            return None
        m2m = params.get("station_m2m", params.get("m2m"))
        name = params.get("station_name", params.get("name")) or "charging station"
        return cls(str(name), float(lat), float(lon), endpoint_address(m2m))


def route_xy(frame: UtmFrame, waypoints: list[list[float]]) -> list[XY]:
    """[[lat, lon], ...] -> [(x, y), ...] in the farm's UTM frame."""
    return [frame.to_xy(float(lat), float(lon)) for lat, lon, *_ in waypoints]


def remaining_path(path_xy: list[XY], done_fraction: float) -> list[XY]:
    """The part of a path not yet driven, from `done_fraction` of its length on."""
    if len(path_xy) < 2 or done_fraction <= 0.0:
        return list(path_xy)
    if done_fraction >= 1.0:
        return [path_xy[-1]]
    rest = substring(LineString(path_xy), done_fraction, 1.0, normalized=True)
    coords = list(rest.coords) if rest.geom_type == "LineString" else [rest.coords[0]]
    return [(float(x), float(y)) for x, y, *_ in coords]


class FarmFence:
    """The farm boundary in UTM; answers whether a motion stays inside it."""

    MARGIN_M = 0.3

    def __init__(self, frame: UtmFrame, ring_latlon: list[list[float]] | None) -> None:
        self.polygon: Polygon | None = None
        if ring_latlon and len(ring_latlon) >= 3:
            self.polygon = Polygon(route_xy(frame, ring_latlon))

    def inside(self, x: float, y: float) -> bool:
        return self.polygon is None or self.polygon.contains(Point(x, y))

    def stays_inside(
        self, x: float, y: float, theta: float, u_mps: float, accel_mps2: float, lag_s: float
    ) -> bool:
        """Whether the point the robot would stop at, if it braked now, is inside."""
        if self.polygon is None or u_mps <= 0.0:
            return True
        stop_m = u_mps * u_mps / (2.0 * accel_mps2) + u_mps * lag_s + self.MARGIN_M
        return self.inside(x + stop_m * math.cos(theta), y + stop_m * math.sin(theta))
