"""What a reader hands over, and the checks every route passes, whatever tool wrote it.

Readers only turn bytes into points and rings with their places ("row 5",
"placemark 'North'"); these functions decide what is acceptable, so every
format answers the same way. Field geometry is checked in boundaries.py.
"""

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import shapely
from django.utils.formats import number_format
from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop
from shapely.geometry.base import BaseGeometry

from fleet.shapes import geodesic_distances_m, geodesic_length_m

from .problems import FileProblem, megabytes, whole

# Closer than this, two waypoints are the same place (GNSS logs repeat fixes).
SAME_PLACE_M = 0.01


@dataclass(frozen=True)
class Limits:
    """How much one file may hold; every limit is checked before the work it bounds."""

    max_bytes: int = 10 * 1024 * 1024
    max_points: int = 100_000
    max_jump_m: float = 500.0
    max_fields: int = 1_000  # fields in one file
    max_parts: int = 1_000  # polygons of one field
    max_overlaps: int = 1_000  # pairs of one field's polygons that touch or overlap
    max_crossings: int = 10_000  # places where the outlines of overlapping polygons cross

    @property
    def max_member_bytes(self) -> int:
        # A file inside an archive may unpack to what an upload may be, no more:
        # a KML gains nothing by being zipped except a smaller upload.
        return self.max_bytes


@dataclass
class Upload:
    """One uploaded file, and the files beside it (an ISOXML folder's XFR files)."""

    data: bytes
    filename: str = ""
    limits: Limits = field(default_factory=Limits)
    companions: Mapping[str, bytes] = field(default_factory=dict)


@dataclass
class Waypoint:
    lat: float
    lon: float
    speed: float | None
    where: str


@dataclass
class RawRoute:
    """One line of a file as read, before the shared checks."""

    points: list[Waypoint]
    warnings: list[str] = field(default_factory=list)
    name: str | None = None
    where: str = ""


@dataclass
class RouteFile:
    """Every line a file offers, in the file's order (a GPX of routes, ISOXML guidance lines)."""

    routes: list[RawRoute]
    warnings: list[str] = field(default_factory=list)


@dataclass
class RawPolygon:
    """One polygon as read: rings of (lon, lat), the first the outside."""

    rings: list[list[tuple[float, float]]]
    where: str


@dataclass
class RawField:
    """One field of a file: its polygons (usually one), its place and its own name."""

    polygons: list[RawPolygon]
    where: str = ""
    name: str | None = None
    warnings: list[str] = field(default_factory=list)


@dataclass
class FieldFile:
    fields: list[RawField]
    warnings: list[str] = field(default_factory=list)


def check_size(data: bytes, limits: Limits) -> None:
    if not data or not data.strip():
        raise FileProblem(_("the file is empty"))
    if len(data) > limits.max_bytes:
        raise FileProblem(
            _("the file is %(size)s MB; the limit is %(limit)s MB")
            % {"size": megabytes(len(data)), "limit": megabytes(limits.max_bytes)}
        )


def check_count(count: int, limits: Limits) -> None:
    if count > limits.max_points:
        raise FileProblem(
            _("the file has %(count)s points; the limit is %(limit)s")
            % {"count": whole(count), "limit": whole(limits.max_points)}
        )


def check_field_count(count: int, limits: Limits) -> None:
    if count > limits.max_fields:
        raise FileProblem(
            _("the file has %(count)s fields; the most one file may hold is %(limit)s")
            % {"count": whole(count), "limit": whole(limits.max_fields)}
        )


def parse_number(text: object, what: str, where: str) -> float:
    if type(text) is float or type(text) is int:  # JSON's numbers: no text to parse
        value = float(text)
    else:
        try:
            value = float(str(text).strip())
        except (ValueError, OverflowError):
            raise _not_a_number(text, what, where) from None
    if value != value or value in (float("inf"), float("-inf")):
        raise _not_a_number(text, what, where)
    return value


def lon_lat_point(lon: object, lat: object, where: str) -> Waypoint:
    """A position given longitude first (GeoJSON, KML), as the file wrote its numbers."""
    return Waypoint(
        parse_number(lat, gettext_noop("latitude"), where),
        parse_number(lon, gettext_noop("longitude"), where),
        None,
        where,
    )


def _not_a_number(text: object, what: str, where: str) -> FileProblem:
    # Callers mark `what` with gettext_noop: translated only when a number is refused,
    # not once a coordinate of every file.
    what = _(what)
    found = repr(str(text).strip()[:40])
    return FileProblem(
        _("%(what)s %(found)s is not a number") % {"what": what, "found": found}, where
    )


def negative_speed(speed: float, where: str) -> FileProblem:
    return FileProblem(_("speed %(value)s m/s is negative") % {"value": f"{speed:g}"}, where)


def check_latlon(lat: float, lon: float, where: str) -> None:
    if -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0:
        return
    looks_metric = abs(lat) > 1000 or abs(lon) > 1000
    hint = " " + _("(the numbers look like metres of a map grid, not degrees)")
    hint = hint if looks_metric else ""
    if not -90.0 <= lat <= 90.0:
        message = _("latitude %(value)s is out of range (-90..90)") % {"value": f"{lat:g}"}
        raise FileProblem(message + hint, where)
    message = _("longitude %(value)s is out of range (-180..180)") % {"value": f"{lon:g}"}
    raise FileProblem(message + hint, where)


def check_route(raw: RawRoute, limits: Limits) -> RawRoute:
    """Ranges, repeats, count and jumps; returns the route without repeats."""
    check_count(len(raw.points), limits)
    for p in raw.points:
        check_latlon(p.lat, p.lon, p.where)
    kept, dropped = _drop_repeats(raw.points)
    warnings = list(raw.warnings)
    if dropped:
        shown = ", ".join(dropped[:5]) + (", ..." if len(dropped) > 5 else "")
        warnings.append(
            _("%(count)s repeated point(s) dropped (%(points)s)")
            % {"count": len(dropped), "points": shown}
        )
    if len(kept) < 2:
        where = kept[0].where if kept else raw.where
        raise FileProblem(
            _("a route needs at least two waypoints; found %(count)s") % {"count": len(kept)},
            where,
        )
    _check_jumps(kept, limits.max_jump_m)
    return RawRoute(kept, warnings, raw.name, raw.where)


def _drop_repeats(points: list[Waypoint]) -> tuple[list[Waypoint], list[str]]:
    # Each point against the one before it: a GNSS logger repeats a fix, it does
    # not creep by a centimetre a time, so consecutive gaps are enough.
    if not points:
        return [], []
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
        _(
            "this waypoint is %(gap)s m from the one before it (%(before)s); "
            "the most allowed between two waypoints is %(limit)s m"
        )
        % {"gap": whole(gaps[i]), "before": before.where, "limit": whole(max_jump_m)},
        here.where,
    )


def _gaps_m(points: list[Waypoint]) -> np.ndarray:
    """Metres between consecutive points (haversine, vectorised; only compared with limits)."""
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
        raise FileProblem(
            _("waypoint (%(lat)s, %(lon)s) is outside the farm")
            % {"lat": f"{lat:.6f}", "lon": f"{lon:.6f}"},
            places[first],
        )


def check_near(
    points: list[tuple[float, float]], places: list[str], yard: tuple[float, float], max_m: float
) -> None:
    """Every (lat, lon) within max_m of the yard, or the farthest one named with its distance.

    A farm without a fence has no other check: without this a file in the
    wrong grid or hemisphere would put a route on another continent.
    """
    if not points:
        return
    lats, lons = np.array(points).T
    distances = geodesic_distances_m(yard[0], yard[1], lats, lons)
    farthest = int(np.argmax(distances))
    if distances[farthest] > max_m:
        lat, lon = points[farthest]
        raise FileProblem(
            _(
                "(%(lat)s, %(lon)s) is %(distance)s from the farm's yard; "
                "a farm without a fence takes routes and fields within %(limit)s of it"
            )
            % {
                "lat": f"{lat:.6f}",
                "lon": f"{lon:.6f}",
                "distance": _km(distances[farthest]),
                "limit": _km(max_m),
            },
            places[farthest],
        )


def _km(metres: float) -> str:
    digits = 1 if metres < 100_000 else 0
    return (
        number_format(round(metres / 1000, digits), digits, use_l10n=True, force_grouping=True)
        + " km"
    )


def route_length_m(points: list[tuple[float, float]]) -> float:
    """Geodesic length of a (lat, lon) route, in metres."""
    return geodesic_length_m(points)
