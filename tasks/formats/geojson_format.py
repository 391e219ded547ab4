"""GeoJSON (RFC 7946, [lon, lat]): routes as LineString, MultiPoint or Points; fields as Polygons.

A FeatureCollection of Points is how QGIS and most web tools save waypoints;
their order is a property (seq, order, ...) where one is present, else the
file's order. Features are counted from 1, as a farmer would count them.
"""

import json
from datetime import datetime

from .problems import FileProblem
from .validate import RawField, RawPolygon, RawRoute, Waypoint, parse_number

ORDER_NAMES = ("seq", "sequence", "order", "index", "idx", "wp", "waypoint", "number", "id")
SPEED_NAMES = ("speed", "speed_m_s", "speed_ms")


def load(data: bytes) -> dict:
    try:
        document = json.loads(data.decode("utf-8-sig"))
    except json.JSONDecodeError as problem:
        raise FileProblem(
            f"the file is not valid JSON ({problem.msg})", f"line {problem.lineno}"
        ) from None
    if not isinstance(document, dict):
        raise FileProblem("the GeoJSON file must hold one object")
    return document


def features(document: dict) -> list[tuple[dict | None, dict, str]]:
    """(geometry, properties, where) for every feature, or the bare geometry."""
    kind = document.get("type")
    if kind == "FeatureCollection":
        items = document.get("features") or []
        return [_feature(f, f"feature {i}") for i, f in enumerate(items, start=1)]
    if kind == "Feature":
        return [_feature(document, "feature 1")]
    return [(document, {}, "geometry")]


def _feature(item: object, where: str) -> tuple[dict | None, dict, str]:
    if not isinstance(item, dict):
        raise FileProblem("a feature must be a JSON object", where)
    properties = item.get("properties") or {}
    name = properties.get("name") if isinstance(properties, dict) else None
    label = f"{where} ('{name}')" if name else where
    return item.get("geometry"), properties if isinstance(properties, dict) else {}, label


def read_route(data: bytes) -> RawRoute:
    found = features(load(data))
    lines = [(g, p, w) for g, p, w in found if g and g.get("type") in ("LineString", "MultiPoint")]
    if lines:
        geometry, properties, where = lines[0]
        warnings = [f"the file has {len(lines)} lines; the first ({where}) is used"]
        points = [
            _coordinate(c, f"{where}, coordinate {i}")
            for i, c in enumerate(geometry.get("coordinates") or [], start=1)
        ]
        _apply_speeds(points, properties.get("speeds"))
        return RawRoute(points, warnings if len(lines) > 1 else [])
    multi = [(g, w) for g, _, w in found if g and g.get("type") == "MultiLineString"]
    if multi:
        return _joined_lines(*multi[0])
    points_found = [(g, p, w) for g, p, w in found if g and g.get("type") == "Point"]
    if not points_found:
        kinds = sorted({str((g or {}).get("type")) for g, _, _ in found}) or ["nothing"]
        raise FileProblem(
            "a route needs a LineString, a MultiLineString, a MultiPoint or Point features; "
            "the file has " + ", ".join(kinds)
        )
    return RawRoute(_ordered_points(points_found))


def _joined_lines(geometry: dict, where: str) -> RawRoute:
    parts = geometry.get("coordinates") or []
    points = [
        _coordinate(c, f"{where}, line {n}, coordinate {i}")
        for n, line in enumerate(parts, start=1)
        for i, c in enumerate(line or [], start=1)
    ]
    return RawRoute(points, [f"the {len(parts)} lines of {where} are joined into one route"])


def _apply_speeds(points: list[Waypoint], speeds: object) -> None:
    # Our own export keeps per-point speeds as a "speeds" list beside the line.
    if isinstance(speeds, list) and len(speeds) == len(points):
        for point, speed in zip(points, speeds, strict=True):
            if speed is not None:
                point.speed = parse_number(speed, "speed", point.where)


def _ordered_points(found: list[tuple[dict, dict, str]]) -> list[Waypoint]:
    key = next((k for k in ORDER_NAMES if all(k in p for _, p, _ in found)), None)
    if key is not None:
        found = sorted(found, key=lambda item: _order_value(item[1][key], key, item[2]))
    points = []
    for geometry, properties, where in found:
        point = _coordinate(geometry.get("coordinates"), where)
        speed = next((properties[k] for k in SPEED_NAMES if properties.get(k) is not None), None)
        if speed is not None:
            point.speed = parse_number(speed, "speed", where)
        points.append(point)
    return points


def _order_value(value: object, key: str, where: str) -> float:
    return parse_number(value, f"the order property '{key}'", where)


def _coordinate(value: object, where: str) -> Waypoint:
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise FileProblem(f"a position must be [longitude, latitude]; found {value!r}", where)
    lon = parse_number(value[0], "longitude", where)
    lat = parse_number(value[1], "latitude", where)
    return Waypoint(lat, lon, None, where)


def read_field(data: bytes) -> RawField:
    found = features(load(data))
    polygons: list[RawPolygon] = []
    for geometry, _, where in found:
        kind = (geometry or {}).get("type")
        if kind == "Polygon":
            polygons.append(_polygon(geometry.get("coordinates"), where))
        elif kind == "MultiPolygon":
            for i, rings in enumerate(geometry.get("coordinates") or [], start=1):
                polygons.append(_polygon(rings, f"{where}, polygon {i}"))
    if not polygons:
        kinds = sorted({str((g or {}).get("type")) for g, _, _ in found}) or ["nothing"]
        raise FileProblem(
            "a field needs a Polygon or MultiPolygon; the file has " + ", ".join(kinds)
        )
    return RawField(polygons)


def _polygon(rings: object, where: str) -> RawPolygon:
    if not isinstance(rings, list) or not rings:
        raise FileProblem("a polygon needs at least one ring of positions", where)
    parsed = []
    for ring in rings:
        points = [_coordinate(c, where) for c in (ring if isinstance(ring, list) else [])]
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
