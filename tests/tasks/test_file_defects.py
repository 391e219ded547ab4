"""The twelve ways real farm files went wrong (issue 17), each as the farmer meets it.

Every test here failed before the fix; each checks the behaviour, not the code.
"""

import io
import json
import zipfile
from io import StringIO
from pathlib import Path

import pyproj
import pytest
import shapefile
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.core.management.base import CommandError

from fleet.models import Farm, Field
from tasks.formats import Limits, read_route, write_route
from tasks.models import Route

REAL = Path(__file__).resolve().parent / "files" / "real"
GEOD = pyproj.Geod(ellps="WGS84")
FIELDS = "/api/v1/farms/farm-a/fields/upload"
ROUTES = "/api/v1/farms/farm-a/routes/upload"
# Inside farm A's fence (conftest: a 0.02° square around 60.8707 N, 10.6108 E).
LAT, LON = 60.8707, 10.6108


def square(lon: float, lat: float, side_m: float) -> list[list[float]]:
    """A closed square ring, side_m a side, its south-west corner at (lon, lat)."""
    dlat = side_m / 111_320
    dlon = side_m / (111_320 * 0.48690)  # cos(60.8707°)
    return [[lon, lat], [lon + dlon, lat], [lon + dlon, lat + dlat], [lon, lat + dlat], [lon, lat]]


def geodesic_ha(ring) -> float:
    lons, lats = zip(*ring, strict=True)
    return abs(GEOD.polygon_area_perimeter(lons, lats)[0]) / 10_000


def kml(*placemarks: tuple[str | None, list[list[float]]]) -> bytes:
    body = "".join(
        "<Placemark>"
        + (f"<name>{name}</name>" if name else "")
        + "<Polygon><outerBoundaryIs><LinearRing><coordinates>"
        + " ".join(f"{x},{y}" for x, y in ring)
        + "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
        for name, ring in placemarks
    )
    return f'<kml xmlns="http://www.opengis.net/kml/2.2"><Document>{body}</Document></kml>'.encode()


def preview(world, name: str, data: bytes) -> dict:
    """The upload API's preview of a field file, as the upload page asks for it."""
    answer = world.client(world.operator).post(
        FIELDS, {"file": SimpleUploadedFile(name, data), "preview": "1"}, format="multipart"
    )
    assert answer.status_code == 200, answer.content
    return answer.json()


def run(command: str, *args) -> dict:
    out = StringIO()
    call_command(command, *map(str, args), "--json", stdout=out)
    return json.loads(out.getvalue())


# 1. Several fields in one file became one multi-part field, named after the file.


def test_1_a_whole_farm_kml_makes_one_field_per_placemark_named_from_the_file(world, tmp_path):
    rings = [square(LON + i * 0.002, LAT, 100) for i in range(3)]
    path = tmp_path / "farm.kml"
    path.write_bytes(kml(("Nordre", rings[0]), (None, rings[1]), ("Søndre", rings[2])))

    result = run("import_field", path, "--farm", "farm-a")

    assert [f["name"] for f in result["fields"]] == ["Nordre", "farm 2", "Søndre"]
    for made, ring in zip(result["fields"], rings, strict=True):
        assert made["area_ha"] == pytest.approx(geodesic_ha(ring), rel=0.005)
        assert Field.objects.get(pk=made["id"]).name == made["name"]


def test_1_a_shapefile_of_records_makes_one_field_per_record(world):
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POLYGON)
    writer.field("NAVN", "C", 40)
    for i, name in enumerate(("Bakken", "Jordet")):
        writer.poly([square(LON + i * 0.002, LAT, 100)[::-1]])  # clockwise outsides
        writer.record(name)
    writer.close()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for suffix, part in (("shp", shp), ("shx", shx), ("dbf", dbf)):
            archive.writestr(f"teiger.{suffix}", part.getvalue())

    answer = preview(world, "teiger.zip", buffer.getvalue())

    assert [f["name"] for f in answer["fields"]] == ["Bakken", "Jordet"]


def test_1_picking_one_field_and_naming_it(world, tmp_path):
    path = tmp_path / "farm.geojson"
    features = [
        {
            "type": "Feature",
            "properties": {"Name": n},
            "geometry": {"type": "Polygon", "coordinates": [square(LON + i * 0.002, LAT, 80)]},
        }
        for i, n in enumerate(("A-skiftet", "B-skiftet"))
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))

    result = run(
        "import_field", path, "--farm", "farm-a", "--feature", "B-skiftet", "--name", "Bekken"
    )

    assert [f["name"] for f in result["fields"]] == ["Bekken"]
    with pytest.raises(CommandError, match="a name is for one field, and the file has 2"):
        run("import_field", path, "--farm", "farm-a", "--name", "Bekken 2")


def test_1_a_name_the_farm_has_is_refused_naming_both_and_nothing_is_saved(world, tmp_path):
    path = tmp_path / "farm.kml"
    path.write_bytes(
        kml(("Ny eng", square(LON, LAT, 90)), ("storåker", square(LON + 0.002, LAT, 90)))
    )

    with pytest.raises(CommandError) as caught:
        run("import_field", path, "--farm", "farm-a")

    assert "the file's field 'storåker' (placemark 'storåker')" in str(caught.value)
    assert "the farm's field 'Storåker'" in str(caught.value)
    assert not Field.objects.filter(name="Ny eng").exists()


# 2. Overlapping polygons lost their overlap although the warning said "union".


def test_2_two_overlapping_hectares_are_one_and_three_quarters_with_no_hole(world):
    a = square(LON, LAT, 100)
    b = square(LON + 50 / (111_320 * 0.48690), LAT + 50 / 111_320, 100)
    geometry = {"type": "MultiPolygon", "coordinates": [[a], [b]]}

    answer = preview(world, "two.geojson", json.dumps(geometry).encode())

    assert answer["area_ha"] == pytest.approx(1.75, rel=0.005)
    assert answer["boundary"]["type"] == "Polygon" and len(answer["boundary"]["coordinates"]) == 1
    assert any("overlap by 0.25 ha; the field is their union" in w for w in answer["warnings"])


# 3. ISOXML that keeps its data in XFR external files was refused.


def test_3_a_taskdata_folder_with_xfr_files_is_imported_from_the_command_line(world, tmp_path):
    # The Deutz terminal export's partfield lies in Austria: on farm B, which has no fence,
    # it would be 700 km from the yard; so a farm beside it.
    Farm.objects.create(name="Wieselburg", slug="wieselburg", lat=48.126, lon=15.146)
    folder = tmp_path / "TASKDATA"
    folder.mkdir()
    for name in ("TASKDATA.XML", "PFD00000.XML"):
        (folder / name).write_bytes((REAL / "isoxml-py" / "deutz_export" / name).read_bytes())

    from_folder = run("import_field", folder, "--farm", "wieselburg", "--name", "Folder")
    from_file = run("import_field", folder / "TASKDATA.XML", "--farm", "wieselburg")

    assert from_folder["fields"][0]["area_ha"] == pytest.approx(2.134, rel=0.005)
    assert from_file["fields"][0]["name"] == "TESTFELD"


def test_3_the_upload_takes_taskdata_xml_with_its_xfr_files_as_several_parts(world):
    Farm.objects.create(name="Wieselburg", slug="wieselburg", lat=48.126, lon=15.146)
    from fleet.models import Membership, Role

    Membership.objects.create(
        user=world.owner, farm=Farm.objects.get(slug="wieselburg"), role=Role.OWNER
    )
    deutz = REAL / "isoxml-py" / "deutz_export"
    files = [
        SimpleUploadedFile(n, (deutz / n).read_bytes()) for n in ("PFD00000.XML", "TASKDATA.XML")
    ]

    answer = world.client(world.owner).post(
        "/api/v1/farms/wieselburg/fields/upload",
        {"file": files, "preview": "1"},
        format="multipart",
    )

    assert answer.status_code == 200, answer.json()
    assert [f["name"] for f in answer.json()["fields"]] == ["TESTFELD"]


# 4. A file with no waypoints crashed instead of saying "needs at least two waypoints".


@pytest.mark.parametrize(
    "name, data",
    [
        (
            "camera.plan",
            (REAL / "mavsdk" / "qgroundcontrol_sample_with_digicam_control.plan").read_bytes(),
        ),
        ("home.waypoints", b"QGC WPL 110\r\n0\t1\t0\t16\t0\t0\t0\t0\t60.8707\t10.6108\t100\t1\r\n"),
        ("header.csv", b"lat,lon,speed\r\n"),
    ],
)
def test_4_a_file_without_waypoints_is_a_400_saying_so(world, name, data):
    answer = world.client(world.operator).post(
        ROUTES, {"file": SimpleUploadedFile(name, data)}, format="multipart"
    )

    assert answer.status_code == 400
    assert answer.json()["error"] == "a route needs at least two waypoints; found 0"


def test_4_and_on_the_command_line_a_clean_error(world, tmp_path):
    path = tmp_path / "header.csv"
    path.write_text("lat,lon\n")

    with pytest.raises(CommandError, match="header.csv: a route needs at least two waypoints"):
        run("import_route", path, "--farm", "farm-a")


# 5. GeoJSON in a projected CRS was refused with "latitude 5.22e+06 out of range".


def test_5_a_utm_geojson_with_a_crs_member_is_converted(world):
    to_utm = pyproj.Transformer.from_crs(4326, 32632, always_xy=True)
    ring = square(LON, LAT, 120)
    geometry = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}},
        "features": [
            {
                "type": "Feature",
                "properties": {"navn": "Åkeren"},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [[list(to_utm.transform(x, y)) for x, y in ring]],
                },
            }
        ],
    }

    answer = preview(world, "utm.geojson", json.dumps(geometry).encode())

    [field] = answer["fields"]
    assert field["name"] == "Åkeren"
    assert field["area_ha"] == pytest.approx(geodesic_ha(ring), rel=0.005)
    corners = field["boundary"]["coordinates"][0]
    assert min(corners) == pytest.approx([LON, LAT], abs=1e-7)


def test_5_metres_without_a_crs_member_say_they_look_like_metres(world):
    ring = [[580000, 6750000], [580100, 6750000], [580100, 6750100], [580000, 6750000]]
    data = json.dumps({"type": "Polygon", "coordinates": [ring]}).encode()

    answer = world.client(world.operator).post(
        FIELDS, {"file": SimpleUploadedFile("m.geojson", data), "preview": "1"}, format="multipart"
    )

    assert answer.status_code == 400
    assert "look like metres of a map grid" in answer.json()["error"]


# 6. A shapefile with a degenerate ring crashed (pyshp's RingSamplingError).


def test_6_a_shapefile_ring_of_no_area_is_left_out_with_a_warning(world):
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POLYGON)
    writer.field("NAME", "C", 20)
    flat = [[LON, LAT], [LON + 0.001, LAT], [LON + 0.002, LAT], [LON, LAT]]  # a line: no area
    writer.poly([square(LON, LAT, 100)[::-1], flat])
    writer.record("Flat")
    writer.close()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for suffix, part in (("shp", shp), ("shx", shx), ("dbf", dbf)):
            archive.writestr(f"flat.{suffix}", part.getvalue())

    answer = preview(world, "flat.zip", buffer.getvalue())

    assert len(answer["boundary"]["coordinates"]) == 1  # no hole
    assert "record 1 ('Flat'), ring 2: a ring of no area was left out" in answer["warnings"]


# 7. Areas were measured in the farm's own UTM zone; a farm without a fence had no check.


def test_7_a_seattle_field_on_a_norwegian_farm_has_its_geodesic_area(world):
    ring = [
        [-122.335, 47.608],
        [-122.334, 47.608],
        [-122.334, 47.6086],
        [-122.335, 47.6086],
        [-122.335, 47.608],
    ]
    answer = world.client(world.owner).post(
        FIELDS,
        {
            "file": SimpleUploadedFile(
                "seattle.geojson", json.dumps({"type": "Polygon", "coordinates": [ring]}).encode()
            )
        },
        format="multipart",
    )

    assert answer.status_code == 201
    assert answer.json()["area_ha"] == pytest.approx(geodesic_ha(ring), rel=0.001)  # 0.46, not 0.62
    assert Field.objects.get(name="seattle").area_ha == pytest.approx(geodesic_ha(ring), rel=0.001)


def test_7_a_farm_without_a_fence_refuses_a_route_far_from_its_yard_with_the_distance(world):
    # Farm B (59.66 N, 10.78 E) has no fence; Apelsvoll is 135 km north of it.
    csv = f"lat,lon\n{LAT},{LON}\n{LAT + 0.001},{LON}\n".encode()

    answer = world.client(world.outsider).post(
        "/api/v1/farms/farm-b/routes/upload",
        {"file": SimpleUploadedFile("far.csv", csv)},
        format="multipart",
    )

    assert answer.status_code == 400
    assert answer.json()["where"] == "row 3"
    assert (
        "km from the farm's yard" in answer.json()["error"]
        and "within 50.0 km" in answer.json()["error"]
    )
    assert not Route.objects.filter(farm=world.farm_b, name="far").exists()


def test_7_a_stored_route_length_is_geodesic(world):
    points = [(LAT, LON), (LAT + 0.002, LON + 0.002)]
    csv = "lat,lon\n" + "".join(f"{a},{b}\n" for a, b in points)

    answer = world.client(world.operator).post(
        ROUTES, {"file": SimpleUploadedFile("diag.csv", csv.encode())}, format="multipart"
    )

    _, _, metres = GEOD.inv(LON, LAT, LON + 0.002, LAT + 0.002)
    assert Route.objects.get(pk=answer.json()["route"]["id"]).length_m == pytest.approx(
        metres, abs=0.01
    )


# 8. A GPX export dropped per-waypoint speeds.


def test_8_a_gpx_export_keeps_the_speeds_and_the_importer_reads_them_back():
    points = [(LAT, LON), (LAT + 0.0005, LON), (LAT + 0.001, LON + 0.0005)]
    speeds = [1.5, None, 2.25]

    route = read_route(write_route(points, speeds, "gpx", "Row 7"), "row7.gpx")

    assert route.speeds == speeds
    assert route.name == "Row 7"


# 9. ArduPilot's 0,0 ("current position") was read as a place.


def test_9_a_mission_planner_file_ending_at_0_0_is_read_not_refused_by_the_jump_check():
    data = (REAL / "dronekit" / "mpmission.txt").read_bytes()

    route = read_route(data, "mpmission.txt", Limits(max_jump_m=2_000))

    assert all(lat < -35 for lat, _ in route.points)
    assert any("0, 0 means the vehicle's current position" in w for w in route.warnings)


# 10. QGroundControl .plan version 1 was refused; complex items were skipped silently.


def test_10_a_version_1_plan_with_coordinates_is_read():
    items = [
        {
            "type": "missionItem",
            "command": 22,
            "frame": 3,
            "coordinate": [LAT, LON, 10],
            "param1": 0,
            "param2": 0,
            "param3": 0,
            "param4": 0,
        },
        {
            "type": "missionItem",
            "command": 16,
            "frame": 3,
            "coordinate": [LAT + 0.0005, LON, 10],
            "param1": 0,
            "param2": 0,
            "param3": 0,
            "param4": 0,
        },
        {
            "type": "missionItem",
            "command": 16,
            "frame": 3,
            "coordinate": [LAT + 0.001, LON, 10],
            "param1": 0,
            "param2": 0,
            "param3": 0,
            "param4": 0,
        },
    ]
    plan = {"fileType": "Plan", "version": 1, "mission": {"version": 1, "items": items}}

    route = read_route(json.dumps(plan).encode(), "old.plan")

    assert route.points == [(LAT + 0.0005, LON), (LAT + 0.001, LON)]


def test_10_a_survey_says_it_is_driven_along_its_transects():
    data = (REAL / "mavsdk" / "qgroundcontrol_sample_with_survey.plan").read_bytes()

    route = read_route(data, "survey.plan", Limits(max_jump_m=1_000))

    said = "mission item 2: the survey's transects (12 generated mission items) are driven"
    assert f"{said} as waypoints" in route.warnings


# 11. Names in the file were ignored.


def test_11_placemark_and_feature_names_name_the_fields(world):
    feature = {
        "type": "Feature",
        "properties": {"Name": "Haugen"},
        "geometry": {"type": "Polygon", "coordinates": [square(LON, LAT, 60)]},
    }
    client = world.client(world.operator)

    for name, data in (
        ("x.kml", kml(("Lia", square(LON, LAT, 60)))),
        ("y.geojson", json.dumps(feature).encode()),
    ):
        client.post(FIELDS, {"file": SimpleUploadedFile(name, data)}, format="multipart")

    assert Field.objects.filter(name__in=["Lia", "Haugen"]).count() == 2
    assert not Field.objects.filter(name__in=["x", "y"]).exists()


# 12. A Norwegian Excel-style CSV was refused.


def test_12_a_norwegian_excel_csv_is_read():
    data = (
        "\ufeffsep=;\r\nPunkt;Breddegrad;Lengdegrad;Hastighet (km/t)\r\n"
        "1;60,870100;10,610100;7,2\r\n2;60,870300;10,610400;9\r\n"
    ).encode("utf-8")

    route = read_route(data, "rute.csv")

    assert route.points == [(60.8701, 10.6101), (60.8703, 10.6104)]
    assert route.speeds == pytest.approx([2.0, 2.5])


@pytest.mark.parametrize(
    "header",
    [
        "latitud;longitud;hastighet",  # Swedish
        "breddegrad;længdegrad;hastighed",  # Danish
        "Breitengrad;Längengrad;Geschwindigkeit",  # German
        "latitude;longitude;vitesse",  # French
        "Breite;Länge;Geschwindigkeit [m/s]",  # German, short
    ],
)
def test_12_european_column_names_are_understood(header):
    data = f"{header}\r\n60,8701;10,6101;1,5\r\n60,8703;10,6104;2\r\n".encode()

    route = read_route(data, "rute.csv")

    assert route.points == [(60.8701, 10.6101), (60.8703, 10.6104)]
    assert route.speeds == [1.5, 2.0]
