"""A zipped ESRI shapefile (.shp, .shx, .dbf, and usually .prj) of field boundaries.

Shapefiles from farm software are often in a national grid (UTM, ETRS89
/ NTM); with a .prj the coordinates are turned into WGS84, without one they
must already be longitude/latitude.
"""

import io
import zipfile

import shapefile
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError

from .problems import FileProblem
from .validate import RawField, RawPolygon
from .zipped import open_zip, read_member

POLYGON_TYPES = {shapefile.POLYGON, shapefile.POLYGONZ, shapefile.POLYGONM}


def read_field(data: bytes) -> RawField:
    archive = open_zip(data)
    members = _members(archive)
    try:
        reader = shapefile.Reader(
            shp=io.BytesIO(members["shp"]),
            shx=io.BytesIO(members["shx"]) if "shx" in members else None,
            dbf=io.BytesIO(members["dbf"]) if "dbf" in members else None,
        )
    except shapefile.ShapefileException as problem:
        raise FileProblem(f"the shapefile cannot be read ({problem})") from None
    if reader.shapeType not in POLYGON_TYPES:
        raise FileProblem(f"the shapefile holds {reader.shapeTypeName} shapes, not polygons")
    to_wgs84 = _transformer(members.get("prj"))
    polygons = [
        p
        for i, shape in enumerate(reader.iterShapes(), start=1)
        for p in _polygons(shape, f"record {i}", to_wgs84)
    ]
    warnings = [] if to_wgs84 is None else ["coordinates converted to WGS84 from the .prj's grid"]
    return RawField(polygons, warnings, _name(reader))


def _name(reader: shapefile.Reader) -> str | None:
    """The first record's name column, as farm software labels its fields."""
    if not reader.numRecords:
        return None
    record = reader.record(0).as_dict()
    for key, value in record.items():
        if key.lower() in {"name", "navn", "field", "field_name", "fieldname"} and value:
            return str(value).strip()
    return None


def _members(archive: zipfile.ZipFile) -> dict[str, bytes]:
    found: dict[str, bytes] = {}
    for name in archive.namelist():
        suffix = name.rsplit(".", 1)[-1].lower()
        if suffix in {"shp", "shx", "dbf", "prj"} and suffix not in found:
            found[suffix] = read_member(archive, name)
    if "shp" not in found:
        raise FileProblem("the zip file holds no .shp file")
    return found


def _transformer(prj: bytes | None) -> Transformer | None:
    if not prj:
        return None
    try:
        crs = CRS.from_wkt(prj.decode("latin-1"))
    except CRSError as problem:
        raise FileProblem(
            f"the .prj file is not a coordinate system pyproj knows ({problem})"
        ) from None
    # ESRI names WGS84 "GCS_WGS_1984", so compare the datum, not the name.
    if crs.is_geographic and "84" in crs.datum.name:
        return None
    return Transformer.from_crs(crs, 4326, always_xy=True)


def _polygons(shape, where: str, to_wgs84: Transformer | None) -> list[RawPolygon]:
    geometry = shape.__geo_interface__
    if geometry.get("type") == "Polygon":
        groups = [geometry["coordinates"]]
    elif geometry.get("type") == "MultiPolygon":
        groups = geometry["coordinates"]
    else:
        return []
    return [RawPolygon([_ring(ring, to_wgs84) for ring in rings], where) for rings in groups]


def _ring(ring, to_wgs84: Transformer | None) -> list[tuple[float, float]]:
    if to_wgs84 is None:
        return [(float(x), float(y)) for x, y, *_ in ring]
    xs, ys = to_wgs84.transform([p[0] for p in ring], [p[1] for p in ring])
    return list(zip(map(float, xs), map(float, ys), strict=True))
