"""ISO 11783-10 (ISOXML) task data from farm management software and terminals.

TASKDATA.XML is the main file; terminals often keep its records in external
files beside it, named by XFR elements (`<XFR A="PFD00000" B="1"/>` means
PFD00000.XML, whose root <XFC> holds the partfields). Those come from the
same zip, or from the folder the TASKDATA.XML was picked from.

Every partfield (PFD) with a boundary polygon (PLN type 1) is a field named
by its designator (PFD C); its line strings (LSG) are outsides (type 1) and
holes (type 2), and a hole written in a PLN of its own is put in the outside
that holds it. Every guidance pattern (GPN in a GGP, version 4) or guidance
line string (LSG type 5, version 3) is a line on offer, named by its
designator. Points (PNT) hold latitude in C and longitude in D.
"""

from collections import ChainMap
from collections.abc import Iterator, Mapping

from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop
from lxml import etree
from shapely.geometry import Point, Polygon

from .problems import FileProblem, place
from .validate import (
    FieldFile,
    RawField,
    RawPolygon,
    RawRoute,
    RouteFile,
    Upload,
    Waypoint,
    parse_number,
)
from .xml import local, parse_xml
from .zipped import Archive, open_zip

BOUNDARY, EXTERIOR, INTERIOR, GUIDANCE = "1", "1", "2", "5"
# GPN C: 1 AB line, 2 A+ (a point and a heading), 3 curve, 4 pivot, 5 spiral.
GUIDANCE_KINDS = {
    "1": gettext_noop("AB line"),
    "2": gettext_noop("A+ line"),
    "3": gettext_noop("curve"),
    "4": gettext_noop("pivot"),
    "5": gettext_noop("spiral"),
}
DRIVABLE = {"1", "3", None}
MAX_EXTERNAL_FILES = 100


def taskdata(upload: Upload) -> etree._Element:
    """The task data with every XFR external file's records put in its place."""
    main, files = _files(upload)
    root = parse_xml(files[main]).getroot()
    if local(root) != "ISO11783_TaskData":
        raise FileProblem(
            _("the root element is <%(tag)s>, not <ISO11783_TaskData>") % {"tag": local(root)}
        )
    _include_external(root, files, main)
    return root


def _files(upload: Upload) -> tuple[str, Mapping[str, bytes]]:
    """The main file's name and every file beside it, by name."""
    if not upload.data.startswith(b"PK\x03\x04"):
        main = upload.filename or "TASKDATA.XML"
        # ChainMap reads a companion only when an XFR names it.
        return main, ChainMap({main: upload.data}, upload.companions)  # type: ignore[arg-type]
    archive = open_zip(upload.data, upload.limits)
    names = [n for n in archive.names() if n.lower().endswith(".xml")]
    found = next((n for n in names if _base(n) == "taskdata.xml"), None)
    if found is None:
        raise FileProblem(_("the zip file holds no TASKDATA.XML"))
    return found, _Lazy(archive, names)


class _Lazy(Mapping):
    """A zip's XML members, unpacked only when asked for (most are never needed)."""

    def __init__(self, archive: Archive, names: list[str]) -> None:
        self.archive, self.names = archive, names

    def __getitem__(self, name: str) -> bytes:
        if name not in self.names:
            raise KeyError(name)
        return self.archive.read(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def _base(name: str) -> str:
    return name.replace("\\", "/").rsplit("/", 1)[-1].lower()


def _folder(name: str) -> str:
    return name.replace("\\", "/").rsplit("/", 1)[0].lower() if "/" in name else ""


def _include_external(root: etree._Element, files: Mapping[str, bytes], main: str) -> None:
    references = [e for e in root if isinstance(e.tag, str) and local(e) == "XFR"]
    if len(references) > MAX_EXTERNAL_FILES:
        raise FileProblem(
            _("TASKDATA.XML names %(count)s external files; the limit is %(limit)s")
            % {"count": len(references), "limit": MAX_EXTERNAL_FILES}
        )
    by_name = {(_folder(n), _base(n)): n for n in files}
    for reference in references:
        wanted = f"{reference.get('A') or ''}.xml".lower()
        name = by_name.get((_folder(main), wanted))
        if name is None:
            if wanted.startswith("pfd"):  # partfields are what is read here
                raise FileProblem(
                    _(
                        "TASKDATA.XML keeps records in %(file)s, which is missing; "
                        "upload the whole TASKDATA folder (or its zip)"
                    )
                    % {"file": wanted.upper()},
                    "XFR " + (reference.get("A") or ""),
                )
            continue
        external = parse_xml(files[name]).getroot()
        if local(external) != "XFC":
            raise FileProblem(
                _("the root element is <%(tag)s>, not <XFC>") % {"tag": local(external)},
                wanted.upper(),
            )
        root.extend(list(external))


def _all(element: etree._Element, tag: str) -> list[etree._Element]:
    return [e for e in element.iter() if isinstance(e.tag, str) and local(e) == tag]


def _direct(element: etree._Element, tag: str) -> list[etree._Element]:
    return [e for e in element if isinstance(e.tag, str) and local(e) == tag]


def _name(element: etree._Element, attribute: str) -> str | None:
    return (element.get(attribute) or "").strip() or None


def _label(numbered: str, named: str, number: int, name: str | None) -> str:
    """An element by its designator ("partfield 'South'"), else by its number."""
    return named % {"name": name} if name else numbered % {"number": number}


def _partfield(number: int, name: str | None) -> str:
    return _label(_("partfield %(number)s"), _("partfield '%(name)s'"), number, name)


def _points(lsg: etree._Element, where: str) -> list[Waypoint]:
    points = []
    point_at = _("point %(number)s")
    for i, pnt in enumerate(_direct(lsg, "PNT"), start=1):
        at = f"{where}, {place(point_at, i)}"
        lat = parse_number(pnt.get("C"), gettext_noop("latitude (PNT C)"), at)
        lon = parse_number(pnt.get("D"), gettext_noop("longitude (PNT D)"), at)
        points.append(Waypoint(lat, lon, None, at))
    return points


def read_route(upload: Upload) -> RouteFile:
    root = taskdata(upload)
    routes: list[RawRoute] = []
    warnings: list[str] = []
    for f, pfd in enumerate(_all(root, "PFD"), start=1):
        field = _partfield(f, _name(pfd, "C"))
        patterns = _all(pfd, "GPN")
        for g, gpn in enumerate(patterns, start=1):
            name = _name(gpn, "B")
            pattern = _label(
                _("guidance pattern %(number)s"), _("guidance pattern '%(name)s'"), g, name
            )
            where = f"{field}, {pattern}"
            kind = gpn.get("C")
            if kind not in DRIVABLE:
                what = _(GUIDANCE_KINDS.get(kind or "", gettext_noop("unknown pattern")))
                skipped = _("the %(kind)s is not a line to drive; skipped") % {"kind": what}
                warnings.append(f"{where}: {skipped}")
                continue
            lines = _direct(gpn, "LSG")
            routes += [RawRoute(_points(lsg, where), [], name, where) for lsg in lines]
        if not patterns:  # ISOXML version 3: guidance lines straight under the partfield
            lines = [lsg for lsg in _direct(pfd, "LSG") if lsg.get("A") == GUIDANCE]
            for n, lsg in enumerate(lines, start=1):
                name = _name(lsg, "B")
                line = _label(_("guidance line %(number)s"), _("guidance line '%(name)s'"), n, name)
                where = f"{field}, {line}"
                routes.append(RawRoute(_points(lsg, where), [], name, where))
    if not routes:
        raise FileProblem(_("the TASKDATA.XML has no guidance lines (GPN or LSG of type 5)"))
    return RouteFile(routes, warnings)


def read_field(upload: Upload, polygon_type: str = BOUNDARY) -> FieldFile:
    """Every partfield's boundary; with another `polygon_type` its polygons of that type
    (the work records' export writes the worked area as type 8, "other")."""
    root = taskdata(upload)
    fields = []
    for f, pfd in enumerate(_all(root, "PFD"), start=1):
        name = _name(pfd, "C")
        where = _partfield(f, name)
        # Only the partfield's own PLNs: a guidance group (GGP) has boundaries of its own.
        plns = [pln for pln in _direct(pfd, "PLN") if pln.get("A") == polygon_type]
        if plns:
            fields.append(RawField(_polygons(plns, where), where, name))
    if not fields:
        if polygon_type == BOUNDARY:
            raise FileProblem(
                _("the TASKDATA.XML has no partfield boundary (PFD with a PLN of type 1)")
            )
        raise FileProblem(
            _("the TASKDATA.XML has no partfield polygon of type %(type)s") % {"type": polygon_type}
        )
    return FieldFile(fields)


def _polygons(plns: list[etree._Element], where: str) -> list[RawPolygon]:
    outsides: list[list[tuple[float, float]]] = []
    holes: list[list[tuple[float, float]]] = []
    for pln in plns:
        for lsg in _direct(pln, "LSG"):
            ring = [(p.lon, p.lat) for p in _points(lsg, where)]
            if lsg.get("A") == EXTERIOR:
                outsides.append(ring)
            elif lsg.get("A") == INTERIOR:
                holes.append(ring)
    if not outsides:
        raise FileProblem(_("the boundary polygon has no exterior line string (LSG A=1)"), where)
    polygons = [[ring] for ring in outsides]
    for hole in holes:
        polygons[_holder(outsides, hole)].append(hole)
    many = len(polygons) > 1
    polygon_at = _("polygon %(number)s")
    return [
        RawPolygon(rings, f"{where}, {place(polygon_at, i)}" if many else where)
        for i, rings in enumerate(polygons, start=1)
    ]


def _holder(outsides: list[list[tuple[float, float]]], hole: list[tuple[float, float]]) -> int:
    """The outside a hole lies in (terminals write a hole's PLN apart from its field's)."""
    if len(outsides) == 1 or len(hole) < 3:
        return 0
    inside = Point(hole[0])
    return next(
        (i for i, ring in enumerate(outsides) if len(ring) >= 3 and Polygon(ring).covers(inside)),
        0,
    )
