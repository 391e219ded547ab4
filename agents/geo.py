"""WGS84 <-> UTM for a farm, and the compass/maths heading conversions.

Wire, database and browser speak latitude/longitude in degrees and compass
headings (0 = north, clockwise) from TRUE north, as receivers (HDT), ROS
(REP 103 yaw from true east) and the browser give them. Control code speaks
UTM metres and the paper's θ (radians counter-clockwise from grid east). UTM's
grid north differs from true north by the meridian convergence γ (1.41° at
Apelsvoll, 4.3° at 4° E in Norway's widened zone 32): `UtmFrame.theta_from_true`
and `UtmFrame.true_from_theta` convert between the two for a position, with
pyproj's own γ. These helpers are the only place the two meet. They live in
agents/ (which never imports Django) so the vehicles and the server share one
implementation; fleet.geo re-exports them.
"""

import math
from functools import lru_cache

from pyproj import CRS, Proj, Transformer


def utm_zone(lat: float, lon: float) -> int:
    """The UTM zone number, with Norway's and Svalbard's exceptions."""
    if not (-80.0 <= lat <= 84.0):
        raise ValueError(f"latitude {lat} is outside the UTM range (-80..84)")
    lon = ((lon + 180.0) % 360.0) - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        return 32  # south-west Norway is widened to zone 32
    if 72.0 <= lat <= 84.0 and lon >= 0.0:
        for edge, svalbard_zone in ((9.0, 31), (21.0, 33), (33.0, 35), (42.0, 37)):
            if lon < edge:
                return svalbard_zone
    return min(zone, 60)


def utm_epsg(lat: float, lon: float) -> int:
    return (32600 if lat >= 0 else 32700) + utm_zone(lat, lon)


@lru_cache(maxsize=64)
def _transformers(epsg: int) -> tuple[Transformer, Transformer]:
    utm = CRS.from_epsg(epsg)
    forward = Transformer.from_crs(4326, utm, always_xy=True)
    back = Transformer.from_crs(utm, 4326, always_xy=True)
    return forward, back


@lru_cache(maxsize=8)
def _projection(epsg: int) -> Proj:
    return Proj(CRS.from_epsg(epsg))


@lru_cache(maxsize=4096)
def _convergence_deg(epsg: int, lat_e4: int, lon_e4: int) -> float:
    # Per ten-thousandth of a degree (about 10 m): γ changes by under 0.0001° across it,
    # and a vehicle asks again only every few metres.
    factors = _projection(epsg).get_factors(lon_e4 / 1e4, lat_e4 / 1e4)
    return float(factors.meridian_convergence)


class UtmFrame:
    """The metric frame of one farm: to_xy(lat, lon) and to_latlon(x, y)."""

    def __init__(self, epsg: int) -> None:
        self.epsg = epsg
        self._forward, self._back = _transformers(epsg)

    @classmethod
    def around(cls, lat: float, lon: float) -> "UtmFrame":
        return cls(utm_epsg(lat, lon))

    def to_xy(self, lat: float, lon: float) -> tuple[float, float]:
        x, y = self._forward.transform(lon, lat)
        return float(x), float(y)

    def to_latlon(self, x: float, y: float) -> tuple[float, float]:
        lon, lat = self._back.transform(x, y)
        return float(lat), float(lon)

    def convergence_deg(self, lat: float, lon: float) -> float:
        """Meridian convergence γ at a point: true north lies γ anticlockwise of grid north.

        Positive east of the zone's central meridian in the northern hemisphere.
        """
        return _convergence_deg(self.epsg, round(lat * 1e4), round(lon * 1e4))

    def theta_from_true(self, heading_deg: float, lat: float, lon: float) -> float:
        """A true compass heading at (lat, lon) -> θ in the grid, radians CCW from grid east."""
        return compass_to_theta(heading_deg - self.convergence_deg(lat, lon))

    def true_from_theta(self, theta_rad: float, lat: float, lon: float) -> float:
        """θ in the grid at (lat, lon) -> the true compass heading in degrees [0, 360)."""
        return (theta_to_compass(theta_rad) + self.convergence_deg(lat, lon)) % 360.0

    def many_to_xy(self, lats, lons):
        return self._forward.transform(lons, lats)

    def many_to_latlon(self, xs, ys):
        lons, lats = self._back.transform(xs, ys)
        return lats, lons


def compass_to_theta(heading_deg: float) -> float:
    """Compass bearing in degrees -> θ in radians CCW from east, in (-π, π]."""
    return wrap_angle(math.radians(90.0 - heading_deg))


def theta_to_compass(theta_rad: float) -> float:
    """θ in radians CCW from east -> compass bearing in degrees, in [0, 360)."""
    return (90.0 - math.degrees(theta_rad)) % 360.0


def wrap_angle(angle_rad: float) -> float:
    """An angle wrapped to (-π, π]."""
    wrapped = math.atan2(math.sin(angle_rad), math.cos(angle_rad))
    return math.pi if wrapped == -math.pi else wrapped


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance in metres (haversine; good to 0.5 % on a farm)."""
    r = 6371008.8
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(min(1.0, math.sqrt(a)))
