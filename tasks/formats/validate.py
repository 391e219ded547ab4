"""Checks shared by every format: size, ranges, count, jumps, repeats, repairs.

Readers only turn bytes into points with their places ("row 5"); these
functions decide what is acceptable, so every format answers the same way.
"""

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.validation import explain_validity, make_valid

from agents.geo import UtmFrame, distance_m

from .problems import FileProblem

# Closer than this, two waypoints are the same place (GNSS logs repeat fixes).
SAME_PLACE_M = 0.01


@dataclass(frozen=True)
class Limits:
    max_bytes: int = 10 * 1024 * 1024
    max_points: int = 100_000
    max_jump_m: float = 500.0


@dataclass
class Waypoint:
    lat: float
    lon: float
    speed: float | None
    where: str


@dataclass
class RawRoute:
    """What a reader found, before the shared checks."""

    points: list[Waypoint]
    warnings: list[str] = field(default_factory=list)
    name: str | None = None


@dataclass
class RawPolygon:
    """One polygon as read: rings of (lon, lat), the first the outside."""

    rings: list[list[tuple[float, float]]]
    where: str


@dataclass
class RawField:
    polygons: list[RawPolygon]
    warnings: list[str] = field(default_factory=list)
    name: str | None = None


def check_size(data: bytes, limits: Limits) -> None:
    if not data or not data.strip():
        raise FileProblem("the file is empty")
    if len(data) > limits.max_bytes:
        raise FileProblem(
            f"the file is {len(data) / 1e6:.1f} MB; the limit is {limits.max_bytes / 1e6:.1f} MB"
        )


def check_count(count: int, limits: Limits) -> None:
    if count > limits.max_points:
        raise FileProblem(f"the file has {count:,} points; the limit is {limits.max_points:,}")


def parse_number(text: object, what: str, where: str) -> float:
    try:
        value = float(str(text).strip())
    except ValueError:
        raise FileProblem(f"{what} {str(text).strip()!r} is not a number", where) from None
    if value != value or value in (float("inf"), float("-inf")):
        raise FileProblem(f"{what} {text!r} is not a number", where)
    return value


def check_latlon(lat: float, lon: float, where: str) -> None:
    if not -90.0 <= lat <= 90.0:
        raise FileProblem(f"latitude {lat:g} is out of range (-90..90)", where)
    if not -180.0 <= lon <= 180.0:
        raise FileProblem(f"longitude {lon:g} is out of range (-180..180)", where)


def check_route(raw: RawRoute, limits: Limits) -> RawRoute:
    """Ranges, repeats, count and jumps; returns the route without repeats."""
    check_count(len(raw.points), limits)
    for p in raw.points:
        check_latlon(p.lat, p.lon, p.where)
    kept, dropped = _drop_repeats(raw.points)
    warnings = list(raw.warnings)
    if dropped:
        shown = ", ".join(dropped[:5]) + (", ..." if len(dropped) > 5 else "")
        warnings.append(f"{len(dropped)} repeated point(s) dropped ({shown})")
    if len(kept) < 2:
        where = kept[0].where if kept else ""
        raise FileProblem(f"a route needs at least two waypoints; found {len(kept)}", where)
    _check_jumps(kept, limits.max_jump_m)
    return RawRoute(kept, warnings, raw.name)


def _drop_repeats(points: list[Waypoint]) -> tuple[list[Waypoint], list[str]]:
    # Each point against the one before it: a GNSS logger repeats a fix, it does
    # not creep by a centimetre a time, so consecutive gaps are enough.
    repeat = np.concatenate([[False], _gaps_m(points) < SAME_PLACE_M])
    kept = [p for p, r in zip(points, repeat, strict=True) if not r]
    dropped = [p.where for p, r in zip(points, repeat, strict=True) if r]
    return kept, dropped


def _check_jumps(points: list[Waypoint], max_jump_m: float) -> None:
    gaps = _gaps_m(points)
    if not len(gaps) or gaps.max() <= max_jump_m:
        return
    i = int(np.argmax(gaps > max_jump_m))
    before, here = points[i], points[i + 1]
    raise FileProblem(
        f"this waypoint is {gaps[i]:,.0f} m from the one before it ({before.where}); "
        f"the most allowed between two waypoints is {max_jump_m:,.0f} m",
        here.where,
    )


def _gaps_m(points: list[Waypoint]) -> np.ndarray:
    """Metres between consecutive points (haversine, as agents.geo.distance_m, vectorised)."""
    if len(points) < 2:
        return np.zeros(0)
    lat = np.radians([p.lat for p in points])
    lon = np.radians([p.lon for p in points])
    a = (
        np.sin(np.diff(lat) / 2) ** 2
        + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(np.diff(lon) / 2) ** 2
    )
    return 2 * 6371008.8 * np.arcsin(np.minimum(1.0, np.sqrt(a)))


def check_inside(
    points: list[tuple[float, float]], places: list[str], boundary_lonlat: BaseGeometry
) -> None:
    """Every (lat, lon) inside the farm's boundary, or the first one outside named."""
    if not points:
        return
    lats, lons = np.array(points).T
    inside = shapely.covers(boundary_lonlat, shapely.points(lons, lats))
    if not inside.all():
        first = int(np.argmin(inside))
        lat, lon = points[first]
        raise FileProblem(f"waypoint ({lat:.6f}, {lon:.6f}) is outside the farm", places[first])


def route_length_m(points: list[tuple[float, float]]) -> float:
    return sum(distance_m(a[0], a[1], b[0], b[1]) for a, b in zip(points, points[1:], strict=False))


def build_field(raw: RawField, limits: Limits) -> tuple[Polygon | MultiPolygon, list[str]]:
    """The field's polygon (lon, lat), repaired when the repair is unambiguous."""
    if not raw.polygons:
        raise FileProblem("the file has no polygon to use as a field boundary")
    check_count(sum(len(r) for p in raw.polygons for r in p.rings), limits)
    warnings = list(raw.warnings)
    polygons = [_polygon(p, warnings) for p in raw.polygons]
    shape = polygons[0] if len(polygons) == 1 else MultiPolygon(polygons)
    if not shape.is_valid:
        # Two polygons of one file that overlap: the field is their union.
        shape = _only_polygons(make_valid(shape), "the polygons of the file")
        warnings.append("the file's polygons overlap; the field is their union")
    return shape, warnings


def _polygon(raw: RawPolygon, warnings: list[str]) -> Polygon:
    for ring in raw.rings:
        for lon, lat in ring:
            check_latlon(lat, lon, raw.where)
    outer = raw.rings[0] if raw.rings else []
    if len({(round(x, 10), round(y, 10)) for x, y in outer}) < 3:
        raise FileProblem("a boundary needs at least three distinct corners", raw.where)
    polygon = Polygon(outer, raw.rings[1:])
    if polygon.is_valid:
        return polygon
    return _repair(polygon, raw.where, warnings)


def _repair(polygon: Polygon, where: str, warnings: list[str]) -> Polygon:
    """Repair only when the repaired area equals the drawn one.

    A ring that touches itself at a corner (a pinched field) keeps its area
    when split at the touch: unambiguous. A ring that crosses itself (a bow
    tie) does not: its two lobes wind opposite ways, and guessing which area
    the farmer meant would hide a drawing mistake, so it is refused.
    """
    reason = explain_validity(polygon)
    drawn = _signed_area(polygon)
    repaired = _only_polygons(make_valid(polygon), where)
    if abs(repaired.area - drawn) > 1e-6 * max(drawn, 1e-12):
        raise FileProblem(f"the boundary is not a valid polygon ({reason})", where)
    if isinstance(repaired, MultiPolygon) and len(repaired.geoms) == 1:
        repaired = repaired.geoms[0]
    warnings.append(f"{where}: the boundary was repaired ({reason})")
    return repaired


def _signed_area(polygon: Polygon) -> float:
    """The area as drawn: rings' shoelace areas, holes subtracted."""
    shell = abs(_shoelace(polygon.exterior.coords))
    holes = sum(abs(_shoelace(r.coords)) for r in polygon.interiors)
    return shell - holes


def _shoelace(coords) -> float:
    pts = list(coords)
    return 0.5 * sum(x1 * y2 - x2 * y1 for (x1, y1), (x2, y2) in zip(pts, pts[1:], strict=False))


def _only_polygons(geometry: BaseGeometry, where: str) -> Polygon | MultiPolygon:
    parts = [g for g in getattr(geometry, "geoms", [geometry]) if isinstance(g, Polygon)]
    parts += [
        p for g in getattr(geometry, "geoms", []) if isinstance(g, MultiPolygon) for p in g.geoms
    ]
    if not parts:
        raise FileProblem("the boundary encloses no area", where)
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def area_ha(boundary_lonlat: Polygon | MultiPolygon) -> float:
    centre = boundary_lonlat.centroid
    frame = UtmFrame.around(centre.y, centre.x)
    metric = shapely.transform(boundary_lonlat, lambda c: _lonlat_to_xy(frame, c))
    return metric.area / 10_000.0


def _lonlat_to_xy(frame: UtmFrame, lonlat: np.ndarray) -> np.ndarray:
    xs, ys = frame.many_to_xy(lonlat[:, 1], lonlat[:, 0])
    return np.column_stack([xs, ys])
