"""Builds the zipped fixtures (KMZ, zipped shapefiles) the way the tools ship them.

Run from this folder: python make_binary_files.py. The outputs are committed.
"""

import io
import zipfile
from pathlib import Path

import shapefile
from pyproj import Transformer

HERE = Path(__file__).parent
OUTER = [(10.6100, 60.8700), (10.6100, 60.8720), (10.6150, 60.8720), (10.6150, 60.8700)]
HOLE = [(10.6120, 60.8708), (10.6125, 60.8708), (10.6125, 60.8711), (10.6120, 60.8711)]
UTM32_PRJ = (
    'PROJCS["WGS_1984_UTM_Zone_32N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",'
    'SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],'
    'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",0.0],'
    'PARAMETER["Central_Meridian",9.0],PARAMETER["Scale_Factor",0.9996],'
    'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]'
)


def kmz(source: str, target: str) -> None:
    with zipfile.ZipFile(HERE / target, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("doc.kml", (HERE / source).read_bytes())
        archive.writestr("files/readme.txt", "made in Google Earth Pro")


def shapefile_zip(target: str, utm: bool) -> None:
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POLYGON)
    writer.field("NAME", "C", 40)
    # Shapefile rings: the outside clockwise, holes counter-clockwise.
    rings = [OUTER + OUTER[:1], HOLE + HOLE[:1]]
    if utm:
        to_utm = Transformer.from_crs(4326, 32632, always_xy=True)
        rings = [[to_utm.transform(x, y) for x, y in ring] for ring in rings]
    writer.poly(rings)
    writer.record("Barley north")
    writer.close()
    with zipfile.ZipFile(HERE / target, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("barley/barley.shp", shp.getvalue())
        archive.writestr("barley/barley.shx", shx.getvalue())
        archive.writestr("barley/barley.dbf", dbf.getvalue())
        if utm:
            archive.writestr("barley/barley.prj", UTM32_PRJ)


if __name__ == "__main__":
    kmz("route.kml", "route.kmz")
    kmz("field.kml", "field.kmz")
    shapefile_zip("field_shp.zip", utm=False)
    shapefile_zip("field_utm32_shp.zip", utm=True)
