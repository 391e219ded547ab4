"""GeoJSON (RFC 7946, [lon, lat]): routes as LineString, MultiPoint or Points; fields as Polygons.

A FeatureCollection of Points is how QGIS and most web tools save waypoints;
their order is a property (seq, order, ...) where one is present, else the
file's order. Every polygon feature is a field of its own, named by its
"name" (or "Name", "navn", ...) property. GDAL and QGIS still write the
2008 "crs" member for layers in a map grid (UTM metres): such coordinates
are converted (crs.py). Features are counted from 1, as a farmer would.
"""

import json
from datetime import datetime

from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop

from .crs import Grid, grid_of
from .problems import FileProblem, place
from .validate import (
    FieldFile,
    RawField,
    RawPolygon,
    RawRoute,
    RouteFile,
    Upload,
    Waypoint,
    check_field_count,
    lon_lat_point,
    parse_number,
)

ORDER_NAMES = ("seq", "sequence", "order", "index", "idx", "wp", "waypoint", "number", "id")
SPEED_NAMES = ("speed", "speed_m_s", "speed_ms")
NAME_KEYS = (
    "name", "navn", "namn", "nom", "field_name", "fieldname", "field", "feldname", "skiftenavn",
    "title", "label",
)  # fmt: skip
POLYGON_KINDS = {"Polygon", "MultiPolygon", "GeometryCollection"}
# GeometryCollections inside GeometryCollections: no tool nests them deeper.
MAX_NESTING = 8


def load(data: bytes) -> dict:
    document = load_json(data)
    if not isinstance(document, dict):
        raise FileProblem(_("the GeoJSON file must hold one object"))
    return document


def load_json(data: bytes) -> object:
    """JSON, with every way Python's parser can fail turned into a FileProblem."""
    try:
        return json.loads(data.decode("utf-8-sig"))
    except json.JSONDecodeError as problem:
        raise FileProblem(
            _("the file is not valid JSON (%(reason)s)") % {"reason": problem.msg},
            place(_("line %(number)s"), problem.lineno),
        ) from None
    except UnicodeDecodeError:
        raise FileProblem(_("the JSON file is not UTF-8 text")) from None
    except RecursionError:
        raise FileProblem(_("the JSON is nested too deeply to be a map file")) from None
    except ValueError as problem:  # Python refuses integers of over 4,300 digits
        if "digits" in str(problem):
            raise FileProblem(_("the JSON has a number of over 4,300 digits")) from None
        raise FileProblem(_("the JSON cannot be read (%(reason)s)") % {"reason": problem}) from None


class _Feature:
    def __init__(self, geometry: object, properties: dict, where: str, name: str | None) -> None:
        self.geometry = geometry if isinstance(geometry, dict) else None
        self.properties = properties
        self.where = where
        self.name = name

    @property
    def kind(self) -> str:
        return str((self.geometry or {}).get("type"))


def features(document: dict) -> list[_Feature]:
    """Every feature, or the bare geometry, with its place and name."""
    kind = document.get("type")
    if kind == "FeatureCollection":
        items = document.get("features") or []
        if not isinstance(items, list):
            raise FileProblem(_("'features' must be a list"))
        feature_at = _("feature %(number)s")
        return [_feature(f, place(feature_at, i)) for i, f in enumerate(items, start=1)]
    if kind == "Feature":
        return [_feature(document, place(_("feature %(number)s"), 1))]
    return [_Feature(document, {}, _("geometry"), None)]


def _feature(item: object, where: str) -> _Feature:
    if not isinstance(item, dict):
        raise FileProblem(_("a feature must be a JSON object"), where)
    properties = item.get("properties")
    properties = properties if isinstance(properties, dict) else {}
    name = _name(properties)
    label = f"{where} ('{name}')" if name else where
    return _Feature(item.get("geometry"), properties, label, name)


def _name(properties: dict) -> str | None:
    lowered = {str(k).lower(): v for k, v in properties.items()}
    for key in NAME_KEYS:
        value = lowered.get(key)
        if isinstance(value, str | int | float) and not isinstance(value, bool):
            text = str(value).strip()
            if text:
                return text
    return None


def read_route(upload: Upload) -> RouteFile:
    document = load(upload.data)
    grid = grid_of(document)
    found = features(document)
    lines = [f for f in found if f.kind in ("LineString", "MultiLineString", "MultiPoint")]
    if lines:
        # The places' words translated once a file, not once a line.
        labels = (_("line %(number)s"), _("coordinate %(number)s"))
        routes = [_line(f, *labels) for f in lines]
    else:
        points = [f for f in found if f.kind == "Point"]
        if not points:
            kinds = sorted({f.kind for f in found}) or [_("nothing")]
            raise FileProblem(
                _(
                    "a route needs a LineString, a MultiLineString, a MultiPoint or Point "
                    "features; the file has %(kinds)s"
                )
                % {"kinds": ", ".join(kinds)}
            )
        routes = [RawRoute(_ordered_points(points), name=document_name(document))]
    for route in routes:
        grid.convert_points(route.points)
    return RouteFile(routes, grid.warnings())


def document_name(document: dict) -> str | None:
    name = document.get("name")
    return name.strip() or None if isinstance(name, str) else None


def _line(feature: _Feature, line_at: str, coordinate_at: str) -> RawRoute:
    coordinates = _list(feature.geometry.get("coordinates") if feature.geometry else None)
    if feature.kind == "MultiLineString":
        points = [
            _coordinate(c, f"{feature.where}, {place(line_at, n)}, {place(coordinate_at, i)}")
            for n, line in enumerate(coordinates, start=1)
            for i, c in enumerate(_list(line), start=1)
        ]
        joined = _("the %(count)s lines of %(where)s are joined into one route")
        warnings = [joined % {"count": len(coordinates), "where": feature.where}]
        return RawRoute(
            points, warnings if len(coordinates) > 1 else [], feature.name, feature.where
        )
    points = [
        _coordinate(c, f"{feature.where}, {place(coordinate_at, i)}")
        for i, c in enumerate(coordinates, start=1)
    ]
    _apply_speeds(points, feature.properties.get("speeds"))
    return RawRoute(points, [], feature.name, feature.where)


def _list(value: object) -> list:
    return value if isinstance(value, list) else []


def _apply_speeds(points: list[Waypoint], speeds: object) -> None:
    # Our own export keeps per-point speeds as a "speeds" list beside the line.
    if isinstance(speeds, list) and len(speeds) == len(points):
        for point, speed in zip(points, speeds, strict=True):
            if speed is not None:
                point.speed = parse_number(speed, gettext_noop("speed"), point.where)


def _ordered_points(found: list[_Feature]) -> list[Waypoint]:
    key = next((k for k in ORDER_NAMES if all(k in f.properties for f in found)), None)
    if key is not None:
        what = _("the order property '%(key)s'") % {"key": key}
        found = sorted(found, key=lambda f: parse_number(f.properties[key], what, f.where))
    points = []
    for feature in found:
        point = _coordinate((feature.geometry or {}).get("coordinates"), feature.where)
        speeds = (feature.properties.get(k) for k in SPEED_NAMES)
        speed = next((s for s in speeds if s is not None), None)
        if speed is not None:
            point.speed = parse_number(speed, gettext_noop("speed"), feature.where)
        points.append(point)
    return points


def _coordinate(value: object, where: str) -> Waypoint:
    """A position as read: lat and lon are still the file's own y and x (see Grid)."""
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise FileProblem(
            _("a position must be [longitude, latitude]; found %(found)s")
            % {"found": f"{value!r:.60}"},
            where,
        )
    return lon_lat_point(value[0], value[1], where)


def read_field(upload: Upload) -> FieldFile:
    document = load(upload.data)
    grid = grid_of(document)
    found = features(document)
    check_field_count(sum(f.kind in POLYGON_KINDS for f in found), upload.limits)
    fields: list[RawField] = []
    skipped = 0
    for feature in found:
        polygons = _polygons(feature.geometry, feature.where, 0)
        if polygons:
            fields.append(RawField(polygons, feature.where, feature.name))
        else:
            skipped += 1
    if not fields:
        kinds = sorted({f.kind for f in found}) or [_("nothing")]
        raise FileProblem(
            _("a field needs a Polygon or MultiPolygon; the file has %(kinds)s")
            % {"kinds": ", ".join(kinds)}
        )
    warnings = grid.warnings()
    if skipped:
        warnings.append(
            _("%(count)s feature(s) without a polygon were left out") % {"count": skipped}
        )
    for raw in fields:
        grid.convert_rings(raw.polygons)
    return FieldFile(fields, warnings)


def _polygons(geometry: dict | None, where: str, depth: int) -> list[RawPolygon]:
    kind = (geometry or {}).get("type")
    coordinates = _list((geometry or {}).get("coordinates"))
    if kind == "Polygon":
        return [_polygon(coordinates, where)] if coordinates else []
    if kind == "MultiPolygon":
        many = len(coordinates) > 1
        polygon_at = _("polygon %(number)s")
        return [
            _polygon(_list(rings), f"{where}, {place(polygon_at, i)}" if many else where)
            for i, rings in enumerate(coordinates, start=1)
            if rings
        ]
    if kind == "GeometryCollection" and depth < MAX_NESTING:
        members = _list((geometry or {}).get("geometries"))
        return [p for g in members if isinstance(g, dict) for p in _polygons(g, where, depth + 1)]
    return []


def _polygon(rings: list, where: str) -> RawPolygon:
    parsed = []
    for ring in rings:
        points = [_coordinate(c, where) for c in _list(ring)]
        parsed.append([(p.lon, p.lat) for p in points])
    return RawPolygon(parsed, where)


def write(
    points: list[tuple[float, float]],
    speeds: list[float | None] | None,
    name: str,
    times: list[datetime] | None = None,
) -> bytes:
    properties: dict = {"name": name}
    if speeds:
        properties["speeds"] = speeds
    if times:
        properties["times"] = [t.isoformat() for t in times]
    feature = {
        "type": "Feature",
        "properties": properties,
        "geometry": {"type": "LineString", "coordinates": [[lon, lat] for lat, lon in points]},
    }
    return json.dumps({"type": "FeatureCollection", "features": [feature]}).encode("utf-8")


__all__ = ["Grid", "load", "load_json", "read_field", "read_route", "write"]
