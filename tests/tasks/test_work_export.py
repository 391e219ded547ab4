"""A work record exported for a farm-management system: ISOXML read back by the project's
own importer and by the `isoxml` library with the same areas, GeoJSON and CSV."""

import csv
import io
import struct
import zipfile
from datetime import UTC, datetime, timedelta

import pytest
from isoxml.converter.shapely_geom import ShapelyConverterV4
from isoxml.util.isoxml_io import isoxml_from_path
from shapely.geometry import MultiPolygon, shape

from fleet.shapes import geodesic_area_m2
from tasks.formats.boundaries import build_field
from tasks.formats.isoxml_format import read_field
from tasks.formats.validate import Limits, Upload
from tasks.work import tracker
from tests.tasks.work_drive import rows_drive, store

START = datetime(2026, 12, 18, 9, 0, tzinfo=UTC)


@pytest.fixture
def record_id(world) -> int:
    tracker._rasters.clear()
    world.robot.implement_width_m = 6.0
    world.robot.implement_name = "harrow"
    world.robot.save()
    store(world.robot, rows_drive(world.field, 6.0, rows=6, first_row=2), START)
    tracker.update_all(now=START + timedelta(hours=1))
    return world.client(world.owner).get("/api/v1/work/").json()["results"][0]["id"]


def export(world, record_id: int, kind: str):
    answer = world.client(world.owner).get(f"/api/v1/work/{record_id}/export?format={kind}")
    assert answer.status_code == 200, answer.content[:300]
    return answer


def test_the_geojson_is_the_covered_area_with_the_record(world, record_id):
    answer = export(world, record_id, "geojson")
    assert answer["Content-Type"] == "application/geo+json"
    (feature,) = answer.json()["features"]
    props = feature["properties"]
    assert props["vehicle"] == "Alsvinn" and props["field"] == "Storåker"
    covered_m2 = geodesic_area_m2(shape(feature["geometry"]))
    # The record counts area in cells; the swaths as polygons: the same within a cell's edge.
    assert covered_m2 / 10_000 == pytest.approx(props["worked_area_ha"], rel=0.01)
    assert covered_m2 / 10_000 == pytest.approx(props["covered_ha"], rel=1e-6)


def test_the_isoxml_reads_back_with_the_same_areas(world, record_id, tmp_path):
    answer = export(world, record_id, "isoxml")
    archive = zipfile.ZipFile(io.BytesIO(answer.content))
    assert {"TASKDATA.XML", "TLG00001.XML", "TLG00001.BIN"} <= set(archive.namelist())
    geojson = export(world, record_id, "geojson").json()["features"][0]
    covered_m2 = geodesic_area_m2(shape(geojson["geometry"]))
    field_m2 = world.field.area_ha * 10_000

    # The project's own importer: the field's boundary and the worked area.
    upload = Upload(answer.content, "work.zip")
    (field,) = read_field(upload).fields
    assert build_field(field, Limits()).area_m2 == pytest.approx(field_m2, rel=0.005)
    (worked,) = read_field(upload, polygon_type="8").fields
    assert build_field(worked, Limits()).area_m2 == pytest.approx(covered_m2, rel=0.005)

    # The isoxml library, from the unpacked folder as a terminal would read it.
    archive.extractall(tmp_path)
    taskdata, binaries = isoxml_from_path(tmp_path)
    (partfield,) = taskdata.partfields
    converter = ShapelyConverterV4()
    by_type: dict[str, list] = {}
    for polygon in partfield.polygons:
        by_type.setdefault(polygon.type.value, []).append(converter.to_shapely_polygon(polygon))
    assert geodesic_area_m2(MultiPolygon(by_type["1"])) == pytest.approx(field_m2, rel=0.005)
    assert geodesic_area_m2(MultiPolygon(by_type["8"])) == pytest.approx(covered_m2, rel=0.005)
    (task,) = taskdata.tasks
    assert task.partfield_id_ref == partfield.id and task.status.value == "4"
    assert task.time_logs[0].filename == "TLG00001"
    (device,) = taskdata.devices
    assert device.designator == "Alsvinn"
    assert [e.designator for e in device.elements] == ["Alsvinn", "harrow"]
    # The time log: one 16-byte record (time, position, status) per sample.
    log = binaries["TLG00001"]
    assert len(log) % 16 == 0 and len(log) // 16 > 100
    ms, days, north, east, status, values = struct.unpack_from("<IHiiBB", log)
    assert days == (START.date() - datetime(1980, 1, 1).date()).days
    assert 0 <= ms - 9 * 3600 * 1000 < 60_000 and status == 1 and values == 0
    assert north / 1e7 == pytest.approx(world.field.centre()[0], abs=0.002)


def test_one_record_as_csv(world, record_id):
    answer = export(world, record_id, "csv")
    (row,) = list(csv.DictReader(io.StringIO(answer.content.decode())))
    assert row["id"] == str(record_id) and row["implement"] == "harrow"
