"""Waypoint files and field boundaries in, routes out.

    read_route(data, filename) -> ParsedRoute   (lat, lon) points in driving order
    read_field(data, filename) -> ParsedField   a shapely polygon in (lon, lat)
    write_route(points, speeds, fmt, name) -> bytes   gpx, kml, geojson or csv

Every reader raises FileProblem naming the place in the file; every file
passes the same checks (validate.py), whatever tool wrote it.
"""

import zipfile
from dataclasses import dataclass, field
from datetime import datetime

from shapely.geometry import MultiPolygon, Polygon

from . import (
    csv_format,
    geojson_format,
    gpx_format,
    isoxml_format,
    kml_format,
    qgc_format,
    shapefile_format,
)
from .problems import FileProblem
from .sniff import sniff
from .validate import (
    Limits,
    RawField,
    RawRoute,
    area_ha,
    build_field,
    check_route,
    check_size,
    route_length_m,
)
from .xml import xml_text

__all__ = [
    "EXPORT_FORMATS",
    "FileProblem",
    "Limits",
    "ParsedField",
    "ParsedRoute",
    "read_field",
    "read_route",
    "sniff",
    "write_route",
]


@dataclass
class ParsedRoute:
    points: list[tuple[float, float]]
    speeds: list[float | None] | None
    format: str
    warnings: list[str] = field(default_factory=list)
    places: list[str] = field(default_factory=list)
    name: str | None = None

    @property
    def length_m(self) -> float:
        return route_length_m(self.points)


@dataclass
class ParsedField:
    boundary: Polygon | MultiPolygon
    format: str
    warnings: list[str]
    area_ha: float
    name: str | None = None


def _kml_route(data: bytes) -> RawRoute:
    return kml_format.read_route(kml_format.unzip(data))


def _kml_field(data: bytes) -> RawField:
    return kml_format.read_field(kml_format.unzip(data))


ROUTE_READERS = {
    "csv": csv_format.read,
    "geojson": geojson_format.read_route,
    "gpx": gpx_format.read,
    "kml": kml_format.read_route,
    "kmz": _kml_route,
    "qgc-wpl": qgc_format.read_wpl,
    "qgc-plan": qgc_format.read_plan,
    "isoxml": isoxml_format.read_route,
}
FIELD_READERS = {
    "geojson": geojson_format.read_field,
    "kml": kml_format.read_field,
    "kmz": _kml_field,
    "isoxml": isoxml_format.read_field,
    "shapefile": shapefile_format.read_field,
}
EXPORT_FORMATS = {
    "gpx": ("application/gpx+xml", "gpx"),
    "kml": ("application/vnd.google-earth.kml+xml", "kml"),
    "geojson": ("application/geo+json", "geojson"),
    "csv": ("text/csv", "csv"),
}


def read_route(data: bytes, filename: str = "", limits: Limits | None = None) -> ParsedRoute:
    limits = limits or Limits()
    check_size(data, limits)
    fmt = sniff(data, filename)
    if fmt not in ROUTE_READERS:
        raise FileProblem(f"a {fmt} file holds field boundaries, not a route")
    raw = check_route(_guarded(ROUTE_READERS[fmt], data), limits)
    speeds = [p.speed for p in raw.points]
    return ParsedRoute(
        points=[(p.lat, p.lon) for p in raw.points],
        speeds=speeds if any(s is not None for s in speeds) else None,
        format=fmt,
        warnings=raw.warnings,
        places=[p.where for p in raw.points],
        name=raw.name,
    )


def read_field(data: bytes, filename: str = "", limits: Limits | None = None) -> ParsedField:
    limits = limits or Limits()
    check_size(data, limits)
    fmt = sniff(data, filename)
    if fmt not in FIELD_READERS:
        raise FileProblem(f"a {fmt} file holds a route, not a field boundary")
    raw = _guarded(FIELD_READERS[fmt], data)
    boundary, warnings = build_field(raw, limits)
    return ParsedField(boundary, fmt, warnings, area_ha(boundary), raw.name)


def _guarded(reader, data: bytes):
    """A reader's own slips become FileProblems: a bad file never ends in a 500."""
    try:
        return reader(data)
    except FileProblem:
        raise
    except (
        zipfile.BadZipFile,
        KeyError,
        IndexError,
        TypeError,
        ValueError,
        AttributeError,
        UnicodeDecodeError,
        StopIteration,
    ) as problem:
        raise FileProblem(
            f"the file cannot be read ({type(problem).__name__}: {problem})"
        ) from None


def write_route(
    points: list[tuple[float, float]],
    speeds: list[float | None] | None,
    fmt: str,
    name: str,
    times: list[datetime] | None = None,
) -> bytes:
    """A route (or, with times, a recorded track) in one of EXPORT_FORMATS."""
    name = xml_text(name)  # for every format: other software reads GeoJSON names into XML
    if fmt == "gpx":
        return gpx_format.write(points, speeds, name, times)
    if fmt == "kml":
        return kml_format.write(points, name)
    if fmt == "geojson":
        return geojson_format.write(points, speeds, name, times)
    if fmt == "csv":
        return csv_format.write(points, speeds, times)
    raise ValueError(f"unknown export format {fmt!r}; expected one of {', '.join(EXPORT_FORMATS)}")
