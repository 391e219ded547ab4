"""WGS84 <-> UTM for a farm, and the compass/maths heading conversions.

Wire, database and browser speak latitude/longitude in degrees and compass
headings (0 = north, clockwise). Control code speaks UTM metres and the
paper's θ (radians counter-clockwise from east). These helpers are the only
place the two meet. They live in agents/ (which never imports Django) so the
vehicles and the server share one implementation; fleet.geo re-exports them.
"""

import math
from functools import lru_cache

from pyproj import CRS, Transformer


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
