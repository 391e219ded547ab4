"""Files other software wrote (tests/tasks/files/real/, sources in SOURCES.md), each read right.

Every expectation is worked out here from the file itself by another way
of reading it (a few lines of csv, json or ElementTree, and pyproj's Geod
for areas), never copied from the importer's answer: waypoints in order
within 1e-7 degrees with their speeds, fields with their names, holes and
geodesic areas within 0.5 %. Drone missions jump farther than a tractor's
500 m, so those are read with a larger jump limit; the binary formats
(KMZ, zipped shapefiles, zipped TASKDATA) are built here from real text.
"""

import io
import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pyproj
import pytest
import shapefile

from tasks.formats import FileProblem, Limits, read_fields, read_route

REAL = Path(__file__).resolve().parents[1] / "files" / "real"
GEOD = pyproj.Geod(ellps="WGS84")
FAR = Limits(max_jump_m=10_000_000)  # missions of aircraft and test data across the globe


def data(name: str) -> bytes:
    return (REAL / name).read_bytes()


def assert_points(got, expected) -> None:
    assert len(got) == len(expected)
    for (lat, lon), (lat0, lon0) in zip(got, expected, strict=True):
        assert abs(lat - lat0) < 1e-7 and abs(lon - lon0) < 1e-7


def ring_area_m2(ring) -> float:
    lons, lats = zip(*ring, strict=True)
    return abs(GEOD.polygon_area_perimeter(lons, lats)[0])


def area_ha(outer, holes=()) -> float:
    return (ring_area_m2(outer) - sum(ring_area_m2(h) for h in holes)) / 10_000


def kml_ring(text: str) -> list[tuple[float, float]]:
    return [tuple(map(float, c.split(",")[:2])) for c in text.split()]


# --- Autopilots and ground stations -------------------------------------------------


def wpl_expected(text: str) -> tuple[list[tuple[float, float]], list[float | None]]:
    """NAV_WAYPOINT rows after home, 0,0 left out, speeds from DO_CHANGE_SPEED's param 2."""
    points, speeds, speed = [], [], None
    for line in text.splitlines()[1:]:
        cells = line.split("\t")
        if len(cells) < 12 or cells[0] == "0":
            continue
        command, params = int(cells[3]), [float(c) for c in cells[4:11]]
        if command == 178 and params[1] > 0:
            speed = params[1]
        if command == 16 and (params[4], params[5]) != (0, 0):
            points.append((params[4], params[5]))
            speeds.append(speed)
    return points, speeds


@pytest.mark.parametrize(
    "name",
    [
        "ardupilot/rover1.txt",
        "ardupilot/rover-camera-mission.txt",
        "ardupilot/copter-do-change-speed.txt",
        "mavproxy/cmac-foamy-mission-cw.txt",
        "dronekit/mpmission.txt",
    ],
)
def test_mission_planner_waypoint_files_give_their_waypoints_and_speeds(name):
    points, speeds = wpl_expected(data(name).decode())

    route = read_route(data(name), name, FAR)

    assert route.format == "qgc-wpl"
    assert_points(route.points, points)
    assert route.speeds == (speeds if any(s is not None for s in speeds) else None)


def test_the_rover_mission_changes_speed_where_the_file_says():
    route = read_route(data("ardupilot/rover1.txt"), limits=FAR)

    assert route.speeds[:3] == [5.0, 5.0, 5.0] and route.speeds[3] == 1.0
    assert "line 21: NAV_LOITER_TURNS is not a waypoint; skipped" in route.warnings


def test_a_copter_takeoff_at_0_0_is_the_current_position_not_a_place():
    route = read_route(data("ardupilot/copter-do-change-speed.txt"), limits=FAR)

    assert all(abs(lat) > 1 for lat, _ in route.points)
    assert route.speeds == [4.0, 15.0, 10.0, 16.0]


def test_a_mission_planner_waypoint_at_0_0_is_skipped_with_the_reason():
    route = read_route(data("dronekit/mpmission.txt"), limits=FAR)

    assert "line 9: a waypoint at 0, 0 means the vehicle's current position" in " ".join(
        route.warnings
    )
    assert len(route.points) == 3


def plan_expected(document: dict) -> tuple[list[tuple[float, float]], list[float | None]]:
    points, speeds = [], []
    speed = None

    def walk(items):
        nonlocal speed
        for item in items:
            if item.get("type") == "ComplexItem":
                walk(item["TransectStyleComplexItem"]["Items"])
                continue
            params = item["params"]
            if item["command"] == 178 and params[1] and params[1] > 0:
                speed = params[1]
            if item["command"] == 16:
                points.append((params[4], params[5]))
                speeds.append(speed)

    walk(document["mission"]["items"])
    return points, speeds


@pytest.mark.parametrize(
    "name",
    [
        "qgc/PX4SITL-ArduRover.plan",
        "mavsdk/qgroundcontrol_sample_with_survey.plan",
        "px4/triangle_gripper_package_delivery.plan",
    ],
)
def test_qgroundcontrol_plans_give_their_waypoints_and_speeds(name):
    points, speeds = plan_expected(json.loads(data(name)))

    route = read_route(data(name), name, FAR)

    assert route.format == "qgc-plan"
    assert_points(route.points, points)
    assert route.speeds == (speeds if any(s is not None for s in speeds) else None)


def test_a_survey_is_driven_along_its_transects_with_a_warning():
    document = json.loads(data("mavsdk/qgroundcontrol_sample_with_survey.plan"))
    transects = document["mission"]["items"][1]["TransectStyleComplexItem"]["VisualTransectPoints"]

    route = read_route(data("mavsdk/qgroundcontrol_sample_with_survey.plan"), limits=FAR)

    assert_points(route.points, [tuple(p) for p in transects])
    assert any("survey's transects" in w and "driven as waypoints" in w for w in route.warnings)


def test_a_plan_of_one_camera_command_needs_two_waypoints():
    with pytest.raises(FileProblem, match="a route needs at least two waypoints; found 0"):
        read_route(data("mavsdk/qgroundcontrol_sample_with_digicam_control.plan"), limits=FAR)


def test_a_structure_scan_of_a_real_plan_is_refused_with_the_reason():
    document = json.loads(data("mavsdk/qgroundcontrol_sample_with_survey.plan"))
    survey = document["mission"]["items"][1]
    # QGroundControl's StructureScan item: a polygon and heights, no transects.
    document["mission"]["items"][1] = {
        "type": "ComplexItem",
        "complexItemType": "StructureScan",
        "version": 3,
        "polygon": survey["polygon"],
        "StructureHeight": 100,
        "Layers": 2,
    }

    with pytest.raises(FileProblem) as caught:
        read_route(json.dumps(document).encode(), "scan.plan", FAR)

    assert caught.value.where == "mission item 2"
    assert "structure scan" in caught.value.message and "ground vehicle" in caught.value.message


# --- GPS receivers, apps and GPS libraries ------------------------------------------


def gpx_expected(raw: bytes) -> tuple[list[tuple[float, float]], list[float | None]]:
    """The first route with points, else the first track, else the waypoints."""
    root = ET.fromstring(raw)

    def named(element, tag):
        return [e for e in element if e.tag.rsplit("}", 1)[-1] == tag]

    routes = [named(r, "rtept") for r in named(root, "rte")]
    tracks = [
        [p for s in named(t, "trkseg") for p in named(s, "trkpt")] for t in named(root, "trk")
    ]
    points = next((p for p in routes + tracks if p), None) or named(root, "wpt")
    speeds = []
    for p in points:
        speed = [e.text for e in p.iter() if e.tag.rsplit("}", 1)[-1] == "speed"]
        speeds.append(float(speed[0]) if speed else None)
    return [(float(p.get("lat")), float(p.get("lon"))) for p in points], speeds


@pytest.mark.parametrize(
    "name",
    [
        "gpsbabel/basecamp.gpx",
        "gpxgo/file.gpx",
        "gpxgo/iso8859-1encoded.gpx",
        "opentracks/gpx11_with_speed_no_namespace.gpx",
    ],
)
def test_gpx_files_of_receivers_and_apps_give_their_points_and_speeds(name):
    points, speeds = gpx_expected(data(name))

    route = read_route(data(name), name, FAR)

    assert route.format == "gpx"
    assert_points(route.points, points)
    assert route.speeds == (speeds if any(s is not None for s in speeds) else None)


def test_a_basecamp_route_is_named_and_its_track_is_on_offer_too():
    route = read_route(data("gpsbabel/basecamp.gpx"), limits=FAR)

    assert route.name == "Hwy 119 to Hwy 72"
    assert route.lines == ["Hwy 119 to Hwy 72", "Hwy 119 to Hwy 72 (2)"]


def test_a_gpsbabel_track_of_tiny_floats_drops_its_repeated_point():
    points, _ = gpx_expected(data("gpxpy/track-with-small-floats.gpx"))

    route = read_route(data("gpxpy/track-with-small-floats.gpx"), limits=FAR)

    assert_points(route.points, points[:2])  # the third is the second again
    assert any("1 repeated point(s) dropped" in w for w in route.warnings)


def kml_tracks(raw: bytes) -> list[list[tuple[float, float]]]:
    tracks = []
    for element in ET.fromstring(raw).iter():
        if element.tag.rsplit("}", 1)[-1] == "Track":
            coords = [e.text.split() for e in element if e.tag.endswith("coord") and e.text]
            tracks.append([(float(c[1]), float(c[0])) for c in coords])
    return tracks


@pytest.mark.parametrize("name", ["gpsbabel/opentracks.kml", "gpsbabel/Placemark-Track-1.kml"])
def test_recorded_kml_tracks_give_their_points(name):
    [expected] = kml_tracks(data(name))

    route = read_route(data(name), name)

    assert route.format == "kml"
    assert_points(route.points, expected)


def test_an_opentracks_pause_is_skipped_with_a_warning():
    route = read_route(data("gpsbabel/opentracks.kml"))

    assert route.name == "Wurmlinger Kapelle"
    assert "placemark 'Wurmlinger Kapelle': 2 empty gx:coord (pauses) skipped" in route.warnings


def test_an_opentracks_recording_without_positions_needs_two_waypoints():
    with pytest.raises(FileProblem) as caught:
        read_route(data("opentracks/kml22_without_locations.kml"))

    assert str(caught.value) == "placemark 1: a route needs at least two waypoints; found 0"


def test_point_placemarks_are_a_route_in_document_order():
    root = ET.fromstring(data("fastkml/Document-places.kml"))
    expected = [
        tuple(reversed([float(x) for x in e.text.split(",")[:2]]))
        for e in root.iter()
        if e.tag.endswith("coordinates")
    ]

    route = read_route(data("fastkml/Document-places.kml"), limits=FAR)

    assert_points(route.points, expected)
    assert route.places == ["placemark 'place123'", "placemark 'place456'"]


def csv_expected(raw: bytes, delimiter: str, lat: str, lon: str, speed: str | None):
    import csv

    rows = list(csv.DictReader(io.StringIO(raw.decode()), delimiter=delimiter))
    kept = [r for r in rows if r[lat].strip() and r[lon].strip()]
    points = [(float(r[lat]), float(r[lon])) for r in kept]
    speeds = [float(r[speed]) for r in kept] if speed else None
    return points, speeds


def test_a_gpsbabel_tab_separated_log_keeps_its_speed_column():
    points, speeds = csv_expected(data("gpsbabel/dop-hdop.csv"), "\t", "Lat", "Lon", "Speed (m/s)")

    route = read_route(data("gpsbabel/dop-hdop.csv"), "dop-hdop.csv")

    assert route.format == "csv"
    assert_points(route.points, points)
    assert route.speeds == speeds


def test_an_opentracks_csv_skips_its_marker_rows_and_its_repeat():
    points, speeds = csv_expected(
        data("opentracks/csv_export.csv"), ",", "latitude", "longitude", "speed"
    )
    # the second position repeats the first: one waypoint
    points, speeds = [points[0]] + points[2:], [speeds[0]] + speeds[2:]

    route = read_route(data("opentracks/csv_export.csv"), "csv_export.csv", FAR)

    assert_points(route.points, points)
    assert route.speeds == speeds
    assert route.warnings[0].startswith("7 row(s) without a position skipped (row 2, row 4")


def test_a_csv2geojson_sample_is_a_route():
    points, _ = csv_expected(data("csv2geojson/line.csv"), ",", "lat", "lon", None)

    assert_points(read_route(data("csv2geojson/line.csv"), "line.csv", FAR).points, points)


# --- Field boundaries: KML, GeoJSON, shapefiles --------------------------------------


def kml_fields(raw: bytes) -> dict[str, float]:
    """Each placemark's name and geodesic area (its polygons' outsides less their holes)."""
    out = {}
    for placemark in (e for e in ET.fromstring(raw).iter() if e.tag.endswith("Placemark")):
        name = next((e.text for e in placemark if e.tag.endswith("name")), None)
        total = 0.0
        for polygon in (e for e in placemark.iter() if e.tag.endswith("Polygon")):
            rings = {"outerBoundaryIs": [], "innerBoundaryIs": []}
            for boundary in polygon:
                kind = boundary.tag.rsplit("}", 1)[-1]
                if kind not in rings:
                    continue  # extrude, tessellate, altitudeMode
                coords = [e.text for e in boundary.iter() if e.tag.endswith("coordinates")]
                rings[kind] += [kml_ring(c) for c in coords]
            total += area_ha(rings["outerBoundaryIs"][0], rings["innerBoundaryIs"])
        out[name] = total
    return out


@pytest.mark.parametrize(
    "name, holes",
    [
        ("kml-samples/tennis-poly.kml", {"red": 2, "green": 0}),
        ("gtran-kml/polygon.kml", {"test": 0}),
        ("geosense/polygon.kml", {"The Pentagon": 1}),
    ],
)
def test_kml_polygon_placemarks_are_one_field_each_with_their_names_and_areas(name, holes):
    expected = kml_fields(data(name))

    parsed = read_fields(data(name), name)

    assert {f.name: f.holes for f in parsed.fields} == holes
    for field in parsed.fields:
        assert field.area_ha == pytest.approx(expected[field.name], rel=0.005)


def test_a_multigeometry_of_two_polygons_is_one_field_of_two_parts_named_after_the_file():
    [[outer_a], [outer_b, hole_b]] = [
        [kml_ring(c.text) for c in polygon.iter() if c.tag.endswith("coordinates")]
        for polygon in ET.fromstring(data("tokml/multipolygon.kml")).iter()
        if polygon.tag.endswith("Polygon")
    ]

    [field] = read_fields(data("tokml/multipolygon.kml"), "multipolygon.kml").fields

    assert field.name == "multipolygon"
    assert len(field.boundary.geoms) == 2 and field.holes == 1
    assert field.area_ha == pytest.approx(area_ha(outer_a) + area_ha(outer_b, [hole_b]), rel=0.005)


def test_a_kml_in_a_kmz_is_read_the_same():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("doc.kml", data("kml-samples/tennis-poly.kml"))
        archive.writestr("files/red.png", b"\x89PNG")

    parsed = read_fields(buffer.getvalue(), "tennis.kmz")

    assert parsed.format == "kmz"
    assert [f.name for f in parsed.fields] == ["red", "green"]


def test_gdals_empty_and_degenerate_kml_geometries_are_refused_naming_the_bad_one():
    # Placemarks 1 to 4 are empty polygons; 9 has a hole as big as the field itself.
    with pytest.raises(FileProblem) as caught:
        read_fields(data("gdal/geometries.kml"), "geometries.kml")

    assert caught.value.where == "placemark 9"
    assert "not a valid polygon" in caught.value.message


def test_gdals_good_polygons_can_still_be_picked():
    # Unnamed fields are numbered in the file's order: the first field is placemark 5.
    parsed = read_fields(data("gdal/geometries.kml"), "geometries.kml", only=["geometries 1"])

    [field] = parsed.fields
    assert field.where == "placemark 5"
    assert field.area_ha == pytest.approx(area_ha([(0, 0), (0, 1), (1, 1), (1, 0), (0, 0)]))
    assert parsed.warnings[0].startswith("4 polygon placemark(s) without coordinates left out")


def geojson_fields(raw: bytes) -> dict[str, float]:
    out = {}
    for feature in json.loads(raw)["features"]:
        rings = feature["geometry"]["coordinates"]
        out[feature["properties"].get("name")] = area_ha(rings[0], rings[1:])
    return out


def test_a_collection_of_named_polygons_is_one_field_each_with_its_name():
    expected = geojson_fields(data("openlayers/polygon-samples.geojson"))

    parsed = read_fields(data("openlayers/polygon-samples.geojson"), "polygon-samples.geojson")

    assert [f.name for f in parsed.fields] == list(expected)
    for field in parsed.fields:
        assert field.area_ha == pytest.approx(expected[field.name], rel=0.005)


def test_fiboa_field_boundaries_have_the_registers_areas():
    features = json.loads(data("fiboa/example.json"))["features"]

    parsed = read_fields(data("fiboa/example.json"), "example.json")

    assert [f.name for f in parsed.fields] == ["example 1", "example 2"]  # unnamed: file + number
    for field, feature in zip(parsed.fields, features, strict=True):
        rings = feature["geometry"]["coordinates"]
        assert field.area_ha == pytest.approx(area_ha(rings[0], rings[1:]), rel=0.005)
        assert field.area_ha * 10_000 == pytest.approx(
            feature["properties"]["metrics:area"], rel=0.005
        )


def test_turfs_bare_feature_is_one_field_named_after_the_file():
    ring = json.loads(data("turf/polygon.geojson"))["geometry"]["coordinates"][0]

    [field] = read_fields(data("turf/polygon.geojson"), "polygon.geojson").fields

    assert field.name == "polygon"
    assert field.area_ha == pytest.approx(area_ha(ring), rel=0.005)


def test_a_qgis_layer_in_utm_is_converted_by_its_crs_member():
    document = json.loads(data("qgis/polygon_with_hole.geojson"))
    to_wgs84 = pyproj.Transformer.from_crs(32613, 4326, always_xy=True)
    rings = [
        [to_wgs84.transform(x, y) for x, y in ring]
        for ring in document["features"][0]["geometry"]["coordinates"]
    ]

    [field] = read_fields(
        data("qgis/polygon_with_hole.geojson"), "polygon_with_hole.geojson"
    ).fields

    assert field.holes == 1
    assert field.area_ha == pytest.approx(area_ha(rings[0], rings[1:]), rel=0.005)
    minx, miny, _, _ = field.boundary.bounds
    assert (minx, miny) == pytest.approx(
        (min(p[0] for p in rings[0]), min(p[1] for p in rings[0])), abs=1e-7
    )
    assert field.warnings == [
        "coordinates converted to WGS84 from WGS 84 / UTM zone 13N (EPSG:32613)"
    ]


def test_the_same_layer_in_degrees_under_a_utm_crs_is_refused_naming_the_grid():
    document = json.loads(data("qgis/polygon_with_hole.geojson"))
    to_wgs84 = pyproj.Transformer.from_crs(32613, 4326, always_xy=True)
    geometry = document["features"][0]["geometry"]
    geometry["coordinates"] = [
        [list(to_wgs84.transform(x, y)) for x, y in ring] for ring in geometry["coordinates"]
    ]

    with pytest.raises(FileProblem) as caught:
        read_fields(json.dumps(document).encode(), "degrees.geojson")

    assert "WGS 84 / UTM zone 13N (EPSG:32613)" in caught.value.message
    assert "look like degrees" in caught.value.message


def shapefile_zip(rings_by_record: list[tuple[str, list]], prj: str | None) -> bytes:
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POLYGON)
    writer.field("NAME", "C", 60)
    for name, rings in rings_by_record:
        writer.poly(rings)
        writer.record(name)
    writer.close()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for suffix, part in (("shp", shp), ("shx", shx), ("dbf", dbf)):
            archive.writestr(f"fields/fields.{suffix}", part.getvalue())
        if prj:
            archive.writestr("fields/fields.prj", prj)
    return buffer.getvalue()


def test_a_shapefile_in_an_esri_utm_grid_is_converted_by_its_prj():
    # Google Earth's polygon near Rochester NY, in the NAD83 / UTM 18N grid of a real .prj.
    prj = (REAL / "mapshaper/a_utm.prj").read_text()
    [text] = [
        e.text
        for e in ET.fromstring(data("gtran-kml/polygon.kml")).iter()
        if e.tag.endswith("coordinates")
    ]
    ring = kml_ring(text)
    to_grid = pyproj.Transformer.from_crs(4326, pyproj.CRS.from_wkt(prj), always_xy=True)
    # Shapefile outsides run clockwise.
    clockwise = ring[::-1] if ring_signed(ring) > 0 else ring
    grid_ring = [to_grid.transform(lon, lat) for lon, lat in clockwise]

    [field] = read_fields(shapefile_zip([("Rochester", [grid_ring])], prj), "fields.zip").fields

    assert field.name == "Rochester"
    assert field.area_ha == pytest.approx(area_ha(ring), rel=0.005)
    got = sorted(field.boundary.exterior.coords)[:1]
    assert got[0] == pytest.approx(sorted(ring)[0], abs=1e-6)  # NAD83 vs WGS84: under a metre


def ring_signed(ring) -> float:
    return sum(x1 * y2 - x2 * y1 for (x1, y1), (x2, y2) in zip(ring, ring[1:], strict=False))


def test_a_shapefile_of_fiboa_fields_gives_one_field_per_record_named_by_its_name_column():
    features = json.loads(data("fiboa/example.json"))["features"]
    records = []
    for feature in features:
        ring = feature["geometry"]["coordinates"][0]
        records.append(
            (feature["properties"]["flik"], [ring[::-1] if ring_signed(ring) > 0 else ring])
        )

    parsed = read_fields(shapefile_zip(records, None), "flik.zip")

    assert [f.name for f in parsed.fields] == [f["properties"]["flik"] for f in features]
    for field, feature in zip(parsed.fields, features, strict=True):
        assert field.area_ha == pytest.approx(
            area_ha(feature["geometry"]["coordinates"][0]), rel=0.005
        )


# --- ISOXML from terminals and farm management software ------------------------------


def isoxml_fields(raw: bytes) -> dict[str, tuple[float, float]]:
    """Each partfield's designator, its geodesic area and the area it states (PFD D)."""
    out = {}
    for pfd in ET.fromstring(raw).iter("PFD"):
        outer, holes = [], []
        for pln in (p for p in pfd if p.tag == "PLN" and p.get("A") == "1"):
            for lsg in pln.findall("LSG"):
                ring = [(float(p.get("D")), float(p.get("C"))) for p in lsg.findall("PNT")]
                (outer if lsg.get("A") == "1" else holes).append(ring)
        if outer:
            out[pfd.get("C")] = (area_ha(outer[0], holes), float(pfd.get("D")) / 10_000)
    return out


@pytest.mark.parametrize(
    "name",
    [
        "isoxml-dotnet/TASKDATA.XML",
        "isoxml-py/farmdok_field_export/TASKDATA.XML",
        "isoxml-py/agco_guidance_v4/TASKDATA.XML",
    ],
)
def test_every_partfield_is_a_field_with_its_designator_and_area(name):
    expected = isoxml_fields(data(name))

    parsed = read_fields(data(name), "TASKDATA.XML")

    assert [f.name for f in parsed.fields] == list(expected)
    for field in parsed.fields:
        geodesic, stated = expected[field.name]
        assert field.area_ha == pytest.approx(geodesic, rel=0.005)
        if stated:  # what the farm software itself measured, rounded
            assert field.area_ha == pytest.approx(stated, rel=0.01)


def test_partfields_on_both_sides_of_the_equator_and_the_meridian_keep_their_holes():
    parsed = read_fields(data("isoxml-dotnet/TASKDATA.XML"), "TASKDATA.XML")

    holes = {f.name: f.holes for f in parsed.fields if f.holes}
    assert holes == {"NM_Oxted_NullMeridian_Hole": 1, "MW_LaConc_EC_Equator_Hole": 1}


def test_a_deutz_terminal_export_reads_its_partfield_from_the_xfr_file_beside_it():
    expected = isoxml_fields(data("isoxml-py/deutz_export/PFD00000.XML"))
    companions = {"PFD00000.XML": data("isoxml-py/deutz_export/PFD00000.XML")}

    parsed = read_fields(
        data("isoxml-py/deutz_export/TASKDATA.XML"), "TASKDATA.XML", companions=companions
    )

    [field] = parsed.fields
    assert field.name == "TESTFELD"
    assert field.area_ha == pytest.approx(expected["TESTFELD"][0], rel=0.005)
    assert field.area_ha == pytest.approx(expected["TESTFELD"][1], rel=0.01)


def test_the_same_export_zipped_as_a_taskdata_folder_is_read():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("TASKDATA/TASKDATA.XML", data("isoxml-py/deutz_export/TASKDATA.XML"))
        archive.writestr("TASKDATA/PFD00000.XML", data("isoxml-py/deutz_export/PFD00000.XML"))

    [field] = read_fields(buffer.getvalue(), "taskdata.zip").fields

    assert field.name == "TESTFELD"


def test_the_export_without_its_partfield_file_says_which_file_is_missing():
    with pytest.raises(FileProblem) as caught:
        read_fields(data("isoxml-py/deutz_export/TASKDATA.XML"), "TASKDATA.XML")

    assert "PFD00000.XML" in caught.value.message and "missing" in caught.value.message


def test_a_topcon_export_of_nine_partfields_gives_nine_fields_one_with_its_obstacle_cut_out():
    expected = isoxml_fields(data("isoxml_dart/TASKDATA.XML"))

    parsed = read_fields(data("isoxml_dart/TASKDATA.XML"), "TASKDATA.XML")

    assert [f.name for f in parsed.fields] == list(expected)
    by_name = {f.name: f for f in parsed.fields}
    for name, (geodesic, stated) in expected.items():
        if name != "9 Test G-SDS 2019":
            assert by_name[name].area_ha == pytest.approx(geodesic, rel=0.005)
            assert by_name[name].area_ha == pytest.approx(stated, rel=0.01)
    # The obstacle (a hole written in a PLN of its own) reaches over the field's edge:
    # the field is its outside less the part of the obstacle inside it.
    # Less than the outside (which the terminal states as the partfield's area), more than
    # the outside less the whole obstacle.
    g_sds = by_name["9 Test G-SDS 2019"]
    less_whole_hole, outside = expected["9 Test G-SDS 2019"]
    assert less_whole_hole < g_sds.area_ha < outside * 1.005
    assert any("a hole reaches over the field's edge" in w for w in g_sds.warnings)


def isoxml_lines(raw: bytes) -> list[tuple[str, list[tuple[float, float]]]]:
    lines = []
    for gpn in ET.fromstring(raw).iter("GPN"):
        for lsg in gpn.findall("LSG"):
            points = [(float(p.get("C")), float(p.get("D"))) for p in lsg.findall("PNT")]
            lines.append((gpn.get("B"), points))
    return lines


def test_every_guidance_line_is_on_offer_by_its_designator():
    lines = isoxml_lines(data("isoxml_dart/TASKDATA.XML"))

    first = read_route(data("isoxml_dart/TASKDATA.XML"), "TASKDATA.XML", FAR)
    third = read_route(data("isoxml_dart/TASKDATA.XML"), "TASKDATA.XML", FAR, line="wayline (2)")

    assert first.lines[0] == lines[0][0] and len(first.lines) == len(lines) == 7
    assert first.lines[1:6] == [
        "wayline",
        "wayline (2)",
        "wayline (3)",
        "wayline (4)",
        "wayline (5)",
    ]
    assert_points(first.points, lines[0][1])
    assert_points(third.points, lines[2][1])


def test_an_agco_ab_line_is_a_route_named_by_its_pattern():
    [(name, points)] = isoxml_lines(data("isoxml-py/agco_guidance_v4/TASKDATA.XML"))

    route = read_route(data("isoxml-py/agco_guidance_v4/TASKDATA.XML"), "TASKDATA.XML")

    assert route.name == name == "Set_31024_test3"
    assert_points(route.points, points)


# --- Refused, with the reason ----------------------------------------------------------


def test_an_arcgis_json_layer_is_refused_with_what_to_export_instead():
    with pytest.raises(FileProblem, match="ArcGIS \\(Esri\\) JSON file, not GeoJSON"):
        read_fields(data("fiona/esri.json"), "esri.json")
