"""KML and KMZ (Google Earth, QGIS, most field-mapping apps).

Read with lxml by local names, so KML 2.1, 2.2, 2.3, OGC and Google's gx
namespaces and files with no namespace at all work. Routes on offer are
the LineStrings and recorded tracks (gx:Track, KML 2.3 Track) in document
order, else the Point placemarks; every Polygon placemark is a field of its
own (a MultiGeometry of polygons is one field of several parts), named by
the placemark's <name>, else a name-like ExtendedData value. A KMZ is a zip
with one .kml (doc.kml by custom). Placemarks without coordinates (Google
Earth and GDAL write them) are left out with a warning.
"""

import re
from xml.sax.saxutils import escape

from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop
from lxml import etree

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
from .xml import children, descendants, local, parse_xml
from .zipped import open_zip

NAME_KEYS = {"name", "navn", "namn", "nom", "field", "field_name", "fieldname", "title", "label"}
TRACKS = ("LineString", "Track")


def unzip(upload: Upload) -> bytes:
    archive = open_zip(upload.data, upload.limits)
    names = [n for n in archive.names() if n.lower().endswith(".kml")]
    if not names:
        raise FileProblem(_("the KMZ file holds no .kml document"))
    # doc.kml is the main document by Google's convention; else the first one.
    main = next((n for n in names if n.lower().rsplit("/", 1)[-1] == "doc.kml"), names[0])
    return archive.read(main)


def document(upload: Upload) -> bytes:
    return unzip(upload) if upload.data.startswith(b"PK\x03\x04") else upload.data


class _Placemark:
    def __init__(self, element: etree._Element, where: str, name: str | None) -> None:
        self.element, self.where, self.name = element, where, name


def placemarks(data: bytes) -> list[_Placemark]:
    root = parse_xml(data).getroot()
    # Translated once a file: gettext costs more than reading a placemark.
    named, numbered = _("placemark '%(name)s'"), _("placemark %(number)s")
    found = []
    for number, element in enumerate(descendants(root, "Placemark"), start=1):
        name = _placemark_name(element)
        where = named % {"name": name} if name else place(numbered, number)
        found.append(_Placemark(element, where, name))
    return found


def _placemark_name(placemark: etree._Element) -> str | None:
    names = children(placemark, "name")
    text = (names[0].text or "").strip() if names else ""
    if text:
        return text
    # QGIS and ogr2ogr put a layer's attributes in ExtendedData (SimpleData or Data).
    for data in descendants(placemark, "SimpleData") + descendants(placemark, "Data"):
        if (data.get("name") or "").lower() in NAME_KEYS:
            values = children(data, "value")
            value = ((values[0].text if values else data.text) or "").strip()
            if value:
                return value
    return None


def coordinates(element: etree._Element, where: str, coordinate_at: str = "") -> list[Waypoint]:
    """The <coordinates> text: "lon,lat[,alt]" tuples separated by white space.

    `coordinate_at` is the translated "coordinate %(number)s", for callers that read
    many small elements (a file of Point placemarks)."""
    nodes = children(element, "coordinates")
    text = (nodes[0].text or "") if nodes else ""
    # Some tools write "lon, lat, alt" with spaces after the commas.
    text = re.sub(r"\s*,\s*", ",", text.strip())
    points = []
    coordinate_at = coordinate_at or _("coordinate %(number)s")
    for i, item in enumerate(text.split(), start=1):
        parts = item.split(",")
        at = f"{where}, {place(coordinate_at, i)}"
        if len(parts) < 2:
            raise FileProblem(
                _("coordinate %(found)s must be longitude,latitude[,altitude]")
                % {"found": f"{item!r:.40}"},
                at,
            )
        points.append(lon_lat_point(parts[0], parts[1], at))
    return points


def track_coordinates(track: etree._Element, where: str) -> tuple[list[Waypoint], int]:
    """A recorded track: <gx:coord>lon lat alt</gx:coord>; empty ones (pauses) skipped."""
    points, empty = [], 0
    coordinate_at = _("coordinate %(number)s")
    for i, coord in enumerate(children(track, "coord"), start=1):
        parts = (coord.text or "").split()
        at = f"{where}, {place(coordinate_at, i)}"
        if not parts:
            empty += 1  # OpenTracks marks a pause with an empty <gx:coord/>
            continue
        if len(parts) < 2:
            raise FileProblem(
                _("gx:coord %(found)s must be 'longitude latitude [altitude]'")
                % {"found": f"{coord.text!r:.40}"},
                at,
            )
        points.append(lon_lat_point(parts[0], parts[1], at))
    return points, empty


def read_route(upload: Upload) -> RouteFile:
    found = placemarks(document(upload))
    lines = [
        (e, p)
        for p in found
        for e in p.element.iter()
        if isinstance(e.tag, str) and local(e) in TRACKS
    ]
    routes = [_line(element, placemark) for element, placemark in lines]
    if routes:
        return RouteFile(routes, _empty_lines(routes))
    points = []
    coordinate_at = _("coordinate %(number)s")
    for placemark in found:
        for point in descendants(placemark.element, "Point"):
            read = coordinates(point, placemark.where, coordinate_at)
            points += [_named(p, placemark.where) for p in read[:1]]
    if not points:
        raise FileProblem(_("the KML file has no LineString, track or Point placemarks"))
    return RouteFile([RawRoute(points)])


def _line(element: etree._Element, placemark: _Placemark) -> RawRoute:
    warnings = []
    if local(element) == "Track":
        points, empty = track_coordinates(element, placemark.where)
        if empty:
            skipped = _("%(count)s empty gx:coord (pauses) skipped") % {"count": empty}
            warnings.append(f"{placemark.where}: {skipped}")
    else:
        points = coordinates(element, placemark.where)
    _apply_speeds(points, placemark.element)
    return RawRoute(points, warnings, placemark.name, placemark.where)


def _empty_lines(routes: list[RawRoute]) -> list[str]:
    empty = [r.where for r in routes if not r.points]
    if not empty or len(empty) == len(routes):
        return []
    return [
        _("%(count)s line(s) without coordinates: %(lines)s")
        % {"count": len(empty), "lines": ", ".join(empty[:5])}
    ]


def _apply_speeds(points: list[Waypoint], placemark: etree._Element) -> None:
    # Our own export keeps per-point speeds in <Data name="speeds">, "-" for none.
    for data in descendants(placemark, "Data"):
        if data.get("name") != "speeds":
            continue
        values = children(data, "value")
        cells = ((values[0].text if values else "") or "").split()
        if len(cells) == len(points):
            for point, cell in zip(points, cells, strict=True):
                if cell != "-":
                    point.speed = parse_number(cell, gettext_noop("speed"), point.where)


def _named(point: Waypoint, where: str) -> Waypoint:
    # A Point placemark is one place: its name alone says where it is.
    point.where = where
    return point


def read_field(upload: Upload) -> FieldFile:
    found = [(p, descendants(p.element, "Polygon")) for p in placemarks(document(upload))]
    found = [(placemark, polygons) for placemark, polygons in found if polygons]
    check_field_count(len(found), upload.limits)  # before a single coordinate is read
    fields: list[RawField] = []
    empty: list[str] = []
    for placemark, polygons in found:
        many = len(polygons) > 1
        polygon_at = _("polygon %(number)s")
        read = [
            _polygon(p, f"{placemark.where}, {place(polygon_at, i)}" if many else placemark.where)
            for i, p in enumerate(polygons, start=1)
        ]
        parts = [p for p in read if p is not None]
        if parts:
            fields.append(RawField(parts, placemark.where, placemark.name))
        else:
            empty.append(placemark.where)
    if not fields:
        raise FileProblem(_("the KML file has no Polygon placemarks with coordinates"))
    warnings = []
    if empty:
        shown = ", ".join(empty[:5]) + (", ..." if len(empty) > 5 else "")
        warnings.append(
            _("%(count)s polygon placemark(s) without coordinates left out (%(placemarks)s)")
            % {"count": len(empty), "placemarks": shown}
        )
    return FieldFile(fields, warnings)


def _polygon(polygon: etree._Element, where: str) -> RawPolygon | None:
    outer = [
        _ring(ring, where)
        for boundary in children(polygon, "outerBoundaryIs")
        for ring in children(boundary, "LinearRing")
    ]
    outer = [ring for ring in outer if ring]
    if not outer:
        return None  # <Polygon/>, an empty outerBoundaryIs or LinearRing
    holes = [
        _ring(ring, where)
        for boundary in children(polygon, "innerBoundaryIs")
        for ring in children(boundary, "LinearRing")
    ]
    return RawPolygon(outer[:1] + [h for h in holes if h], where)


def _ring(ring: etree._Element, where: str) -> list[tuple[float, float]]:
    """A ring's (lon, lat) corners; the careful reader names the corner at fault."""
    nodes = children(ring, "coordinates")
    text = re.sub(r"\s*,\s*", ",", ((nodes[0].text or "") if nodes else "").strip())
    try:
        return [(float(lon), float(lat)) for lon, lat, *_ in (t.split(",") for t in text.split())]
    except ValueError:
        return [(p.lon, p.lat) for p in coordinates(ring, where)]


def write(points: list[tuple[float, float]], speeds: list[float | None] | None, name: str) -> bytes:
    coords = " ".join(f"{lon!r},{lat!r}" for lat, lon in points)
    data = ""
    if speeds and any(s is not None for s in speeds):
        cells = " ".join("-" if s is None else repr(s) for s in speeds)
        data = f'<ExtendedData><Data name="speeds"><value>{cells}</value></Data></ExtendedData>'
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{escape(name)}</name><Placemark><name>{escape(name)}</name>{data}"
        f"<LineString><tessellate>1</tessellate><coordinates>{coords}</coordinates>"
        "</LineString></Placemark></Document></kml>\n"
    ).encode()
