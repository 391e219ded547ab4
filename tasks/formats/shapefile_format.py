"""A zipped ESRI shapefile (.shp, .shx, .dbf, and usually .prj) of field boundaries.

Every polygon record is a field, named by a name column (NAME, navn,
FIELD_NAME, ...). Shapefiles from farm software are often in a national
grid (UTM, ETRS89 / NTM); with a .prj the coordinates are turned into
WGS84, without one they must already be longitude/latitude.

Rings are sorted into outsides and holes here rather than by pyshp's
__geo_interface__, which raises on a ring of no area (a degenerate
ring): the ESRI rule is that outsides run clockwise and holes
anticlockwise; a ring of no area is left out with a warning, and a
record pyshp cannot read is refused naming the record.
"""

import io
import struct

import numpy as np
import shapefile
from django.utils.translation import gettext as _
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError
from shapely.geometry import Point, Polygon

from .problems import FileProblem, place
from .validate import FieldFile, RawField, RawPolygon, Upload
from .zipped import Archive, open_zip

POLYGON_TYPES = {shapefile.POLYGON, shapefile.POLYGONZ, shapefile.POLYGONM}
NAME_COLUMNS = (
    "name", "navn", "namn", "nom", "field", "field_name", "fieldname", "feldname",
    "schlagname", "skiftenavn", "teignavn", "label", "title",
)  # fmt: skip
_BROKEN = (shapefile.ShapefileException, struct.error, IndexError, ValueError, EOFError)


def read_field(upload: Upload) -> FieldFile:
    archive = open_zip(upload.data, upload.limits)
    members = _members(archive)
    try:
        reader = shapefile.Reader(
            shp=io.BytesIO(members["shp"]),
            shx=io.BytesIO(members["shx"]) if "shx" in members else None,
            dbf=io.BytesIO(members["dbf"]) if "dbf" in members else None,
        )
        shape_type = reader.shapeType
    except _BROKEN as problem:
        raise FileProblem(
            _("the shapefile cannot be read (%(reason)s)") % {"reason": problem}
        ) from None
    if shape_type not in POLYGON_TYPES:
        raise FileProblem(
            _("the shapefile holds %(kind)s shapes, not polygons") % {"kind": reader.shapeTypeName}
        )
    to_wgs84 = _transformer(members.get("prj"))
    converted = _("coordinates converted to WGS84 from the .prj's grid")
    warnings = [] if to_wgs84 is None else [converted]
    names = _names(reader, warnings)
    fields = []
    record_at = _("record %(number)s")
    for number, shape in _shapes(reader):
        name = names[number - 1] if number - 1 < len(names) else None
        label = place(record_at, number, name)
        polygons = _polygons(shape, label, to_wgs84, warnings)
        if polygons:
            fields.append(RawField(polygons, label, name))
    if not fields:
        raise FileProblem(_("the shapefile has no polygon records"))
    return FieldFile(fields, warnings)


def _shapes(reader: shapefile.Reader):
    """(record number, shape) for every record, a broken record named."""
    number = 0
    iterator = iter(reader.iterShapes())
    while True:
        number += 1
        try:
            shape = next(iterator)
        except StopIteration:
            return
        except _BROKEN as problem:
            raise FileProblem(
                _("the record cannot be read (%(reason)s)") % {"reason": problem},
                place(_("record %(number)s"), number),
            ) from None
        yield number, shape


def _names(reader: shapefile.Reader, warnings: list[str]) -> list[str | None]:
    """Each record's name column, as farm software labels its fields."""
    try:
        columns = [f[0] for f in reader.fields[1:]]
        at = next((i for i, c in enumerate(columns) if c.lower() in NAME_COLUMNS), None)
        if at is None:
            return []
        return [
            (str(r[at]).strip() or None) if r[at] is not None else None
            for r in reader.iterRecords()
        ]
    except (*_BROKEN, UnicodeDecodeError) as problem:
        warnings.append(
            _("the .dbf's names cannot be read (%(reason)s); fields are numbered")
            % {"reason": problem}
        )
        return []


def _members(archive: Archive) -> dict[str, bytes]:
    found: dict[str, bytes] = {}
    for name in archive.names():
        suffix = name.rsplit(".", 1)[-1].lower()
        if suffix in {"shp", "shx", "dbf", "prj"} and suffix not in found:
            found[suffix] = archive.read(name)
    if "shp" not in found:
        raise FileProblem(_("the zip file holds no .shp file"))
    return found


def _transformer(prj: bytes | None) -> Transformer | None:
    if not prj:
        return None
    try:
        crs = CRS.from_wkt(prj.decode("latin-1"))
    except CRSError as problem:
        raise FileProblem(
            _("the .prj file is not a coordinate system pyproj knows (%(reason)s)")
            % {"reason": problem}
        ) from None
    # ESRI names WGS84 "GCS_WGS_1984", so compare the datum, not the name.
    if crs.is_geographic and crs.datum is not None and "84" in crs.datum.name:
        return None
    return Transformer.from_crs(crs, 4326, always_xy=True)


def _polygons(
    shape, where: str, to_wgs84: Transformer | None, warnings: list[str]
) -> list[RawPolygon]:
    if shape.shapeType not in POLYGON_TYPES or not shape.points:
        return []  # a null record
    parts = list(shape.parts) + [len(shape.points)]
    rings = [shape.points[a:b] for a, b in zip(parts, parts[1:], strict=False)]
    outsides, holes = [], []
    for number, ring in enumerate(rings, start=1):
        coords = _ring(ring, to_wgs84)
        area = _signed_area(coords)
        if len(coords) < 4 or area == 0:
            ring_at = place(_("ring %(number)s"), number)
            left_out = _("a ring of no area was left out")
            warnings.append(f"{where}, {ring_at}: {left_out}")
        elif area < 0:
            outsides.append(coords)  # clockwise, the ESRI way for an outside
        else:
            holes.append(coords)
    if not outsides:  # every ring anticlockwise: a tool that ignored the rule
        outsides, holes = holes, []
    polygons = [[ring] for ring in outsides]
    for hole in holes:
        polygons[_holder(outsides, hole)].append(hole)
    many = len(polygons) > 1
    polygon_at = _("polygon %(number)s")
    return [
        RawPolygon(p, f"{where}, {place(polygon_at, i)}" if many else where)
        for i, p in enumerate(polygons, start=1)
    ]


def _ring(ring, to_wgs84: Transformer | None) -> list[tuple[float, float]]:
    xs = np.array([p[0] for p in ring], dtype=float)
    ys = np.array([p[1] for p in ring], dtype=float)
    if to_wgs84 is not None:
        xs, ys = to_wgs84.transform(xs, ys)
    return list(zip(map(float, xs), map(float, ys), strict=True))


def _signed_area(coords: list[tuple[float, float]]) -> float:
    if len(coords) < 3:
        return 0.0
    xs, ys = np.array(coords).T
    return 0.5 * float(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1)))


def _holder(outsides: list[list[tuple[float, float]]], hole: list[tuple[float, float]]) -> int:
    if len(outsides) == 1:
        return 0
    inside = Point(hole[0])
    return next((i for i, ring in enumerate(outsides) if Polygon(ring).covers(inside)), 0)
