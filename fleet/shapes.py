"""GeoJSON polygons checked with shapely (lon, lat order, as GeoJSON has it), and their
geodesic lengths and areas."""

from collections.abc import Sequence

import numpy as np
import shapely
from pyproj import Geod, Transformer
from shapely.geometry import MultiPolygon, Point, Polygon, shape
from shapely.validation import explain_validity


def polygon_from_geojson(geometry) -> Polygon | MultiPolygon:
    """The polygon of a GeoJSON geometry, or ValueError saying what is wrong."""
    if not isinstance(geometry, dict) or geometry.get("type") not in {"Polygon", "MultiPolygon"}:
        raise ValueError("boundary must be a GeoJSON Polygon or MultiPolygon")
    try:
        polygon = shape(geometry)
    except (KeyError, TypeError, ValueError, IndexError) as problem:
        raise ValueError(f"boundary is not a readable polygon: {problem}") from None
    if polygon.is_empty:
        raise ValueError("boundary is empty")
    minx, miny, maxx, maxy = polygon.bounds
    if not (-180 <= minx <= maxx <= 180 and -90 <= miny <= maxy <= 90):
        raise ValueError("boundary has coordinates outside longitude -180..180 / latitude -90..90")
    if not polygon.is_valid:
        raise ValueError(f"boundary is not a valid polygon: {explain_validity(polygon)}")
    return polygon


# Lengths and areas on the WGS84 ellipsoid, the same anywhere on earth: a UTM
# zone is only true near its own meridian (a Seattle field measured in a
# Norwegian farm's zone came out a third too big).
WGS84 = Geod(ellps="WGS84")


def geodesic_area_m2(shape: Polygon | MultiPolygon) -> float:
    """The area of a (lon, lat) polygon in square metres, holes taken out."""
    return sum(_polygon_area_m2(p) for p in getattr(shape, "geoms", [shape]))


def _polygon_area_m2(polygon: Polygon) -> float:
    # Each ring's own area, whatever way round it was drawn.
    outside = _ring_area_m2(polygon.exterior.coords)
    return outside - sum(_ring_area_m2(ring.coords) for ring in polygon.interiors)


def _ring_area_m2(coords) -> float:
    lons, lats = np.asarray(coords, dtype=float).T[:2]
    area, _ = WGS84.polygon_area_perimeter(lons, lats)
    return abs(float(area))


def geodesic_length_m(latlon: Sequence[Sequence[float]]) -> float:
    """The length of a path of (lat, lon) points in metres."""
    if len(latlon) < 2:
        return 0.0
    lats, lons = np.asarray(latlon, dtype=float).T[:2]
    return float(WGS84.line_length(lons, lats))


def geodesic_distances_m(lat: float, lon: float, lats, lons) -> np.ndarray:
    """Metres from one point to each of many."""
    lats = np.atleast_1d(np.asarray(lats, dtype=float))
    lons = np.atleast_1d(np.asarray(lons, dtype=float))
    _, _, distance = WGS84.inv(np.full_like(lons, lon), np.full_like(lats, lat), lons, lats)
    return np.asarray(distance)


# Beyond this a map centred on the point bends a polygon out of shape (at the far side
# of the earth it wraps round the point); the nearest corner is then near enough.
FAR_M = 100_000.0


def metres_outside(polygon: Polygon | MultiPolygon, lat: float, lon: float) -> float:
    """How far a point lies outside a (lon, lat) polygon, in metres: 0 on or inside it.

    Measured in a map centred on the point (azimuthal equidistant), where distances from
    it are true anywhere on earth, the poles too, where a UTM zone would refuse it."""
    corners = np.concatenate(
        [np.asarray(p.exterior.coords) for p in getattr(polygon, "geoms", [polygon])]
    )
    nearest_corner = float(geodesic_distances_m(lat, lon, corners[:, 1], corners[:, 0]).min())
    if nearest_corner > FAR_M:
        return nearest_corner
    around = Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=aeqd +lat_0={lat} +lon_0={lon} +ellps=WGS84"
    )

    def to_metres(lonlat):
        return np.column_stack(around.transform(lonlat[:, 0], lonlat[:, 1]))

    return float(shapely.transform(polygon, to_metres).distance(Point(0.0, 0.0)))
