"""ISO 11783-10 (ISOXML) TASKDATA.XML from farm management software and terminals.

Partfields (PFD) carry boundary polygons (PLN, type 1) whose line strings
(LSG) are the outside (type 1) and holes (type 2); guidance lines are
patterns (GPN) in guidance groups (GGP) in version 4, and bare line strings
of type 5 in version 3. Points (PNT) hold latitude in C and longitude in D.
A zipped TASKDATA folder is read as well.
"""

from lxml import etree

from .problems import FileProblem
from .validate import RawField, RawPolygon, RawRoute, Waypoint, parse_number
from .xml import local, parse_xml
from .zipped import open_zip, read_member

BOUNDARY, EXTERIOR, INTERIOR, GUIDANCE = "1", "1", "2", "5"


def taskdata(data: bytes) -> etree._Element:
    if data.startswith(b"PK\x03\x04"):
        archive = open_zip(data)
        name = next(n for n in archive.namelist() if n.lower().endswith("taskdata.xml"))
        data = read_member(archive, name)
    root = parse_xml(data).getroot()
    if local(root) != "ISO11783_TaskData":
        raise FileProblem(f"the root element is <{local(root)}>, not <ISO11783_TaskData>")
    return root


def _all(element: etree._Element, tag: str) -> list[etree._Element]:
    return [e for e in element.iter() if isinstance(e.tag, str) and local(e) == tag]


def _direct(element: etree._Element, tag: str) -> list[etree._Element]:
    return [e for e in element if isinstance(e.tag, str) and local(e) == tag]


def _label(element: etree._Element, kind: str, number: int, name_attr: str) -> str:
    name = element.get(name_attr)
    return f"{kind} '{name}'" if name else f"{kind} {number}"


def _points(lsg: etree._Element, where: str) -> list[Waypoint]:
    points = []
    for i, pnt in enumerate(_direct(lsg, "PNT"), start=1):
        place = f"{where}, point {i}"
        lat = parse_number(pnt.get("C"), "latitude (PNT C)", place)
        lon = parse_number(pnt.get("D"), "longitude (PNT D)", place)
        points.append(Waypoint(lat, lon, None, place))
    return points


def read_route(data: bytes) -> RawRoute:
    root = taskdata(data)
    lines: list[tuple[etree._Element, str]] = []
    for f, pfd in enumerate(_all(root, "PFD"), start=1):
        field = _label(pfd, "partfield", f, "C")
        for g, gpn in enumerate(_all(pfd, "GPN"), start=1):
            where = f"{field}, {_label(gpn, 'guidance pattern', g, 'B')}"
            lines += [(lsg, where) for lsg in _direct(gpn, "LSG")]
        if not lines:  # ISOXML version 3: guidance lines straight under the partfield
            lines += [(lsg, field) for lsg in _direct(pfd, "LSG") if lsg.get("A") == GUIDANCE]
    if not lines:
        raise FileProblem("the TASKDATA.XML has no guidance lines (GPN or LSG of type 5)")
    warnings = [f"the file has {len(lines)} guidance lines; the first is used"]
    lsg, where = lines[0]
    return RawRoute(_points(lsg, where), warnings if len(lines) > 1 else [])


def read_field(data: bytes) -> RawField:
    root = taskdata(data)
    fields = []
    for f, pfd in enumerate(_all(root, "PFD"), start=1):
        where = _label(pfd, "partfield", f, "C")
        polygons = [_polygon(pln, where) for pln in _direct(pfd, "PLN") if pln.get("A") == BOUNDARY]
        if polygons:
            fields.append((pfd.get("C"), polygons))
    if not fields:
        raise FileProblem("the TASKDATA.XML has no partfield boundary (PFD with a PLN of type 1)")
    name, polygons = fields[0]
    warnings = (
        [f"the file has {len(fields)} partfields; the first is used"] if len(fields) > 1 else []
    )
    return RawField(polygons, warnings, name)


def _polygon(pln: etree._Element, where: str) -> RawPolygon:
    lsgs = _direct(pln, "LSG")
    outer = [lsg for lsg in lsgs if lsg.get("A") == EXTERIOR]
    holes = [lsg for lsg in lsgs if lsg.get("A") == INTERIOR]
    if not outer:
        raise FileProblem("the boundary polygon has no exterior line string (LSG A=1)", where)
    rings = [[(p.lon, p.lat) for p in _points(lsg, where)] for lsg in outer[:1] + holes]
    return RawPolygon(rings, where)
