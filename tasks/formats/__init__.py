"""Waypoint files and field boundaries in, routes out.

    read_route(data, filename, line=...) -> ParsedRoute   (lat, lon) points in driving order
    read_fields(data, filename, only=...) -> ParsedFields  one shapely polygon (lon, lat) a field
    read_field(data, filename) -> ParsedField              a file of exactly one field
    write_route(points, speeds, fmt, name) -> bytes        gpx, kml, geojson or csv

Every reader raises FileProblem naming the place in the file; every file
passes the same checks (validate.py, boundaries.py), whatever tool wrote it.
A file may offer several lines (GPX routes, ISOXML guidance lines): the
first is used unless another is picked by its name. A file of several
fields gives one field each, named from the file's own names.
"""

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import PurePath
from typing import TypeVar

from django.utils.translation import gettext as _
from shapely.geometry import MultiPolygon, Polygon

from fleet.xml_text import xml_text

from . import (
    csv_format,
    geojson_format,
    gpx_format,
    isoxml_format,
    kml_format,
    qgc_format,
    shapefile_format,
)
from .boundaries import build_field
from .problems import FileProblem, listed
from .sniff import sniff
from .validate import (
    FieldFile,
    Limits,
    RawRoute,
    RouteFile,
    Upload,
    check_count,
    check_field_count,
    check_route,
    check_size,
    route_length_m,
)

__all__ = [
    "EXPORT_FORMATS",
    "FileProblem",
    "Limits",
    "ParsedField",
    "ParsedFields",
    "ParsedRoute",
    "read_field",
    "read_fields",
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
    lines: list[str] = field(default_factory=list)  # every line the file offers, by name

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
    where: str = ""
    overlap_ha: float = 0.0

    @property
    def holes(self) -> int:
        return sum(len(p.interiors) for p in getattr(self.boundary, "geoms", [self.boundary]))


@dataclass
class ParsedFields:
    fields: list[ParsedField]
    format: str
    warnings: list[str]
    names: list[str]  # every field the file holds, chosen or not


ROUTE_READERS: dict[str, Callable[[Upload], RouteFile]] = {
    "csv": csv_format.read,
    "geojson": geojson_format.read_route,
    "gpx": gpx_format.read,
    "kml": kml_format.read_route,
    "kmz": kml_format.read_route,
    "qgc-wpl": qgc_format.read_wpl,
    "qgc-plan": qgc_format.read_plan,
    "isoxml": isoxml_format.read_route,
}
FIELD_READERS: dict[str, Callable[[Upload], FieldFile]] = {
    "geojson": geojson_format.read_field,
    "kml": kml_format.read_field,
    "kmz": kml_format.read_field,
    "isoxml": isoxml_format.read_field,
    "shapefile": shapefile_format.read_field,
}
EXPORT_FORMATS = {
    "gpx": ("application/gpx+xml", "gpx"),
    "kml": ("application/vnd.google-earth.kml+xml", "kml"),
    "geojson": ("application/geo+json", "geojson"),
    "csv": ("text/csv", "csv"),
}


def read_route(
    data: bytes,
    filename: str = "",
    limits: Limits | None = None,
    line: str | None = None,
    companions: Mapping[str, bytes] | None = None,
) -> ParsedRoute:
    upload = _upload(data, filename, limits, companions)
    fmt = sniff(data, filename, upload.limits)
    if fmt not in ROUTE_READERS:
        raise FileProblem(_("a %(fmt)s file holds field boundaries, not a route") % {"fmt": fmt})
    found = _guarded(ROUTE_READERS[fmt], upload)
    offered = [r for r in found.routes if r.points] or found.routes[:1]
    names = unique_names([r.name for r in offered], "line", [])
    chosen = _choose_line(offered, names, line)
    raw = offered[chosen]
    warnings = found.warnings + _other_lines(names, chosen, line)
    raw = check_route(
        RawRoute(raw.points, warnings + raw.warnings, raw.name, raw.where), upload.limits
    )
    speeds = [p.speed for p in raw.points]
    return ParsedRoute(
        points=[(p.lat, p.lon) for p in raw.points],
        speeds=speeds if any(s is not None for s in speeds) else None,
        format=fmt,
        warnings=raw.warnings,
        places=[p.where for p in raw.points],
        name=raw.name if len(offered) == 1 else names[chosen],
        lines=names,
    )


def _choose_line(routes: list[RawRoute], names: list[str], wanted: str | None) -> int:
    if not routes:
        raise FileProblem(_("the file has no route"))
    if wanted is None:
        return 0
    picked = _find(names, wanted)
    if picked is None:
        raise FileProblem(
            _("the file has no line called %(wanted)s; it has: %(names)s")
            % {"wanted": repr(wanted), "names": _listed(names)},
            "feature",
        )
    return picked


def _other_lines(names: list[str], chosen: int, wanted: str | None) -> list[str]:
    if len(names) < 2 or wanted is not None:
        return []
    return [
        _(
            "the file has %(count)s lines (%(names)s); '%(chosen)s' is used, "
            "another can be picked by its name"
        )
        % {"count": len(names), "names": _listed(names), "chosen": names[chosen]}
    ]


def read_fields(
    data: bytes,
    filename: str = "",
    limits: Limits | None = None,
    only: list[str] | None = None,
    companions: Mapping[str, bytes] | None = None,
) -> ParsedFields:
    """Every field of the file (or those named in `only`), each checked and measured."""
    upload = _upload(data, filename, limits, companions)
    fmt = sniff(data, filename, upload.limits)
    if fmt not in FIELD_READERS:
        raise FileProblem(_("a %(fmt)s file holds a route, not a field boundary") % {"fmt": fmt})
    found = _guarded(FIELD_READERS[fmt], upload)
    limits = upload.limits
    check_field_count(len(found.fields), limits)
    check_count(sum(len(r) for f in found.fields for p in f.polygons for r in p.rings), limits)
    stem = PurePath(filename).stem or "Field"
    names = field_names([f.name for f in found.fields], stem, found.warnings)
    chosen = _chosen(names, only)
    fields = []
    for i in chosen:
        raw = found.fields[i]
        shape = build_field(raw, limits)
        fields.append(
            ParsedField(
                boundary=shape.shape,
                format=fmt,
                warnings=found.warnings + shape.warnings,
                area_ha=shape.area_m2 / 10_000.0,
                name=names[i],
                where=raw.where,
                overlap_ha=shape.overlap_m2 / 10_000.0,
            )
        )
    return ParsedFields(fields, fmt, found.warnings, names)


def read_field(
    data: bytes,
    filename: str = "",
    limits: Limits | None = None,
    companions: Mapping[str, bytes] | None = None,
) -> ParsedField:
    """The field of a one-field file; a file of several is refused, listing them."""
    parsed = read_fields(data, filename, limits, companions=companions)
    if len(parsed.fields) > 1:
        raise FileProblem(
            _("the file has %(count)s fields (%(names)s); pick one")
            % {"count": len(parsed.fields), "names": _listed(parsed.names)}
        )
    return parsed.fields[0]


def _chosen(names: list[str], only: list[str] | None) -> list[int]:
    if not only:
        return list(range(len(names)))
    chosen = []
    for wanted in only:
        i = _find(names, wanted)
        if i is None:
            raise FileProblem(
                _("the file has no field called %(wanted)s; it has: %(names)s")
                % {"wanted": repr(wanted), "names": _listed(names)},
                "feature",
            )
        if i not in chosen:
            chosen.append(i)
    return sorted(chosen)  # in the file's order, whatever order they were picked in


def field_names(found: list[str | None], stem: str, warnings: list[str]) -> list[str]:
    """The file's own names; the file's name plus a number where it has none.

    A file of one unnamed field gives it the file's name, as before; in a
    file of several, an unnamed field is the file's name with its number in
    the file ("farm 3"). A name used twice in one file is numbered, with a
    warning, so each field can still be picked.
    """
    if len(found) == 1 and not found[0]:
        return [_clean(stem)]
    wanted = [n or f"{stem} {i}" for i, n in enumerate(found, start=1)]
    return unique_names(wanted, stem, warnings)


def unique_names(found: Sequence[str | None], kind: str, warnings: list[str]) -> list[str]:
    names: list[str] = []
    seen: set[str] = set()
    for i, name in enumerate(found, start=1):
        base = _clean(name or f"{kind} {i}")
        candidate, n = base, 2
        while candidate.lower() in seen:
            candidate, n = f"{base[:94]} ({n})", n + 1
        if candidate != base:
            warnings.append(
                _("'%(name)s' names more than one in the file; this one is '%(candidate)s'")
                % {"name": base, "candidate": candidate}
            )
        names.append(candidate)
        seen.add(candidate.lower())
    return names


def _clean(name: str) -> str:
    # The file's name as it is written, less line breaks and what XML cannot hold.
    return re.sub(r"[\r\n\t]+", " ", xml_text(name)).strip()[:100] or "Upload"


def _find(names: list[str], wanted: str) -> int | None:
    exact = next((i for i, n in enumerate(names) if n == wanted.strip()), None)
    if exact is not None:
        return exact
    folded = " ".join(wanted.split()).lower()
    return next((i for i, n in enumerate(names) if " ".join(n.split()).lower() == folded), None)


def _listed(names: list[str]) -> str:
    return listed([f"'{n}'" for n in names])


def _upload(
    data: bytes, filename: str, limits: Limits | None, companions: Mapping[str, bytes] | None
) -> Upload:
    limits = limits or Limits()
    check_size(data, limits)
    return Upload(data, filename, limits, companions or {})


T = TypeVar("T")


def _guarded(reader: Callable[[Upload], T], upload: Upload) -> T:
    """A reader's own slips become FileProblems: a bad file never ends in a 500."""
    try:
        return reader(upload)
    except FileProblem:
        raise
    except RecursionError:
        raise FileProblem(_("the file is nested too deeply to be read")) from None
    except (
        KeyError,
        IndexError,
        TypeError,
        ValueError,
        AttributeError,
        UnicodeDecodeError,
        StopIteration,
        OverflowError,
    ) as problem:
        raise FileProblem(
            _("the file cannot be read (%(reason)s)")
            % {"reason": f"{type(problem).__name__}: {problem}"}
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
        return kml_format.write(points, speeds, name)
    if fmt == "geojson":
        return geojson_format.write(points, speeds, name, times)
    if fmt == "csv":
        return csv_format.write(points, speeds, times)
    raise ValueError(f"unknown export format {fmt!r}; expected one of {', '.join(EXPORT_FORMATS)}")
