import io
import zipfile

import pytest
import shapefile

from tasks.formats import FileProblem, read_field


def test_a_zipped_shapefile_in_wgs84_keeps_its_hole_and_name(file_bytes):
    field = read_field(file_bytes("field_shp.zip"), "barley.zip")

    assert field.format == "shapefile"
    assert field.name == "Barley north"
    assert len(field.boundary.interiors) == 1
    assert field.area_ha == pytest.approx(5.96, abs=0.02)


def test_a_shapefile_in_utm_is_turned_into_wgs84_by_its_prj(file_bytes):
    field = read_field(file_bytes("field_utm32_shp.zip"))
    minx, miny, _, _ = field.boundary.bounds

    assert (minx, miny) == pytest.approx((10.61, 60.87), abs=1e-7)
    assert field.area_ha == pytest.approx(5.96, abs=0.02)
    assert "converted to WGS84" in field.warnings[0]


def test_a_shapefile_of_points_is_no_field():
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POINT)
    writer.field("NAME", "C")
    writer.point(10.61, 60.87)
    writer.record("gate")
    writer.close()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for suffix, part in (("shp", shp), ("shx", shx), ("dbf", dbf)):
            archive.writestr(f"gate.{suffix}", part.getvalue())

    with pytest.raises(FileProblem, match="holds POINT shapes, not polygons"):
        read_field(buffer.getvalue())
