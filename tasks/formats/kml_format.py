"""KML and KMZ (Google Earth, QGIS, most field-mapping apps).

Read with lxml by local names, so KML 2.1, 2.2, OGC and Google's gx
namespaces and files with no namespace at all all work. A route is the
first LineString, else the Point placemarks in document order; a field is
the Polygon placemarks. A KMZ is a zip with one .kml (doc.kml by custom).
"""

from xml.sax.saxutils import escape

from lxml import etree

from .problems import FileProblem
from .validate import RawField, RawPolygon, RawRoute, Waypoint, parse_number
from .xml import children, descendants, local, parse_xml
from .zipped import open_zip, read_member


def unzip(data: bytes) -> bytes:
    archive = open_zip(data)
    names = [n for n in archive.namelist() if n.lower().endswith(".kml")]
    if not names:
        raise FileProblem("the KMZ file holds no .kml document")
    # doc.kml is the main document by Google's convention; else the first one.
    main = next((n for n in names if n.lower().rsplit("/", 1)[-1] == "doc.kml"), names[0])
    return read_member(archive, main)


def placemarks(data: bytes) -> list[tuple[etree._Element, str]]:
    root = parse_xml(data).getroot()
    found = []
    for i, placemark in enumerate(descendants(root, "Placemark"), start=1):
        names = children(placemark, "name")
        name = (names[0].text or "").strip() if names else ""
        found.append((placemark, f"placemark '{name}'" if name else f"placemark {i}"))
    return found


def coordinates(element: etree._Element, where: str) -> list[Waypoint]:
    """The <coordinates> text: "lon,lat[,alt]" tuples separated by white space."""
    nodes = children(element, "coordinates")
    text = (nodes[0].text or "") if nodes else ""
    points = []
    for i, item in enumerate(text.split(), start=1):
        parts = item.split(",")
        place = f"{where}, coordinate {i}"
        if len(parts) < 2:
            raise FileProblem(f"coordinate {item!r} must be longitude,latitude[,altitude]", place)
        lon = parse_number(parts[0], "longitude", place)
        lat = parse_number(parts[1], "latitude", place)
        points.append(Waypoint(lat, lon, None, place))
    return points


def track_coordinates(track: etree._Element, where: str) -> list[Waypoint]:
    """A recorded gx:Track (Google Earth, phone apps): <gx:coord>lon lat alt</gx:coord>."""
    points = []
    for i, coord in enumerate(children(track, "coord"), start=1):
        parts = (coord.text or "").split()
        place = f"{where}, coordinate {i}"
        if len(parts) < 2:
            raise FileProblem(
                f"gx:coord {coord.text!r} must be 'longitude latitude [altitude]'", place
            )
        lon = parse_number(parts[0], "longitude", place)
        lat = parse_number(parts[1], "latitude", place)
        points.append(Waypoint(lat, lon, None, place))
    return points


def read_route(data: bytes) -> RawRoute:
    found = placemarks(data)
    lines = [(e, w) for p, w in found for e in descendants(p, "LineString")]
    lines += [(e, w) for p, w in found for e in descendants(p, "Track")]
    if lines:
        element, where = lines[0]
        warnings = [f"the file has {len(lines)} lines; the first ({where}) is used"]
        read = track_coordinates if local(element) == "Track" else coordinates
        return RawRoute(read(element, where), warnings if len(lines) > 1 else [])
    points = []
    for placemark, where in found:
        for point in descendants(placemark, "Point"):
            points += [_named(p, where) for p in coordinates(point, where)[:1]]
    if not points:
        raise FileProblem("the KML file has no LineString or Point placemarks")
    return RawRoute(points)


def _named(point: Waypoint, where: str) -> Waypoint:
    # A Point placemark is one place: its name alone says where it is.
    point.where = where
    return point


def read_field(data: bytes) -> RawField:
    polygons = []
    for placemark, where in placemarks(data):
        for polygon in descendants(placemark, "Polygon"):
            polygons.append(_polygon(polygon, where))
    if not polygons:
        raise FileProblem("the KML file has no Polygon placemarks")
    return RawField(polygons)


def _polygon(polygon: etree._Element, where: str) -> RawPolygon:
    rings = []
    for boundary in children(polygon, "outerBoundaryIs") + children(polygon, "innerBoundaryIs"):
        for ring in children(boundary, "LinearRing"):
            rings.append([(p.lon, p.lat) for p in coordinates(ring, where)])
    if not rings:
        raise FileProblem("the polygon has no outerBoundaryIs ring", where)
    return RawPolygon(rings, where)


def write(points: list[tuple[float, float]], name: str) -> bytes:
    coords = " ".join(f"{lon!r},{lat!r}" for lat, lon in points)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{escape(name)}</name><Placemark><name>{escape(name)}</name>"
        f"<LineString><tessellate>1</tessellate><coordinates>{coords}</coordinates>"
        "</LineString></Placemark></Document></kml>\n"
    ).encode()
