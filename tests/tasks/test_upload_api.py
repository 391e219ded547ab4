import json
from pathlib import Path

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile

from fleet.models import Field
from tasks.models import Route

FILES = Path(__file__).resolve().parent / "files"
ROUTES = "/api/v1/farms/farm-a/routes/upload"
FIELDS = "/api/v1/farms/farm-a/fields/upload"


def upload(name: str, data: bytes | None = None) -> SimpleUploadedFile:
    return SimpleUploadedFile(name, data if data is not None else (FILES / name).read_bytes())


def test_an_operator_uploads_a_kmz_route(world):
    answer = world.client(world.operator).post(
        ROUTES, {"file": upload("route.kmz"), "name": "Road"}, format="multipart"
    )

    assert answer.status_code == 201
    body = answer.json()
    assert (body["format"], body["waypoints"]) == ("kmz", 4)
    route = Route.objects.get(pk=body["route"]["id"])
    assert (route.name, route.created_by) == ("Road", world.operator)


def test_a_preview_shows_the_points_and_saves_nothing(world):
    before = Route.objects.count()

    answer = world.client(world.owner).post(
        ROUTES, {"file": upload("mission.waypoints"), "preview": "1"}, format="multipart"
    )

    assert answer.status_code == 200
    body = answer.json()
    assert body["route"] is None
    assert body["points"][0] == [60.8701, 10.6101]
    assert any("DO_CHANGE_SPEED" in w for w in body["warnings"])
    assert Route.objects.count() == before


def test_a_route_to_the_charging_station_keeps_its_purpose(world):
    answer = world.client(world.owner).post(
        ROUTES, {"file": upload("route.gpx"), "purpose": "to_charging_station"}, format="multipart"
    )

    assert answer.json()["route"]["purpose"] == "to_charging_station"


def test_a_bad_file_is_a_400_naming_the_place_and_stores_nothing(world):
    bad = upload("rows.csv", b"lat,lon\r\n60.8701,10.6101\r\n60.8702,200\r\n")
    before = Route.objects.count()

    answer = world.client(world.operator).post(ROUTES, {"file": bad}, format="multipart")

    assert answer.status_code == 400
    assert answer.json() == {"error": "longitude 200 is out of range (-180..180)", "where": "row 3"}
    assert Route.objects.count() == before


def test_an_empty_file_is_a_400(world):
    answer = world.client(world.operator).post(
        ROUTES, {"file": upload("e.csv", b"")}, format="multipart"
    )

    assert answer.status_code == 400
    assert answer.json()["where"] == "file"


def test_a_missing_file_names_the_input(world):
    answer = world.client(world.operator).post(ROUTES, {"name": "x"}, format="multipart")

    assert answer.status_code == 400
    assert answer.json()["where"] == "file"


def test_a_file_over_the_size_limit_is_refused(world, settings):
    settings.UPLOAD_MAX_BYTES = 200

    answer = world.client(world.operator).post(
        ROUTES, {"file": upload("route.gpx")}, format="multipart"
    )

    assert answer.status_code == 400
    assert "the limit is" in answer.json()["error"]


def test_a_field_of_another_farm_cannot_be_named(world):
    other = Field.objects.create(farm=world.farm_b, name="B field", boundary=world.field.boundary)

    answer = world.client(world.operator).post(
        ROUTES, {"file": upload("route.gpx"), "field": other.id}, format="multipart"
    )

    assert answer.status_code == 400
    assert answer.json() == {"error": "no such field on this farm", "where": "field"}


def test_a_viewer_may_not_upload(world):
    answer = world.client(world.viewer).post(
        ROUTES, {"file": upload("route.gpx")}, format="multipart"
    )

    assert answer.status_code == 403
    assert answer.json()["error"] == "you are a viewer of this farm and cannot upload files"


def test_farm_b_does_not_see_farm_a(world):
    answer = world.client(world.outsider).post(
        ROUTES, {"file": upload("route.gpx")}, format="multipart"
    )

    assert answer.status_code == 404


def test_an_anonymous_upload_is_refused(world):
    answer = world.client().post(ROUTES, {"file": upload("route.gpx")}, format="multipart")

    assert answer.status_code in (401, 403)


def test_a_shapefile_field_upload_keeps_the_hole_and_shows_the_area(world):
    answer = world.client(world.owner).post(
        FIELDS, {"file": upload("field_shp.zip"), "headland_m": "15"}, format="multipart"
    )

    assert answer.status_code == 201
    body = answer.json()
    assert body["area_ha"] == pytest.approx(5.96, abs=0.02)
    field = Field.objects.get(pk=body["field"]["id"])
    assert (field.name, field.headland_m) == ("Barley north", 15.0)
    assert len(field.boundary["coordinates"]) == 2


def test_a_field_preview_returns_the_boundary_and_saves_nothing(world):
    answer = world.client(world.owner).post(
        FIELDS, {"file": upload("TASKDATA.XML"), "preview": "true"}, format="multipart"
    )

    assert answer.status_code == 200
    assert answer.json()["boundary"]["type"] == "Polygon"
    assert not Field.objects.filter(name="Barley north").exists()


def test_a_bow_tie_field_is_a_400_with_the_reason(world):
    ring = b"[[10.61,60.87],[10.62,60.88],[10.62,60.87],[10.61,60.88],[10.61,60.87]]"
    bow = upload("bow.geojson", b'{"type":"Polygon","coordinates":[' + ring + b"]}")

    answer = world.client(world.owner).post(FIELDS, {"file": bow}, format="multipart")

    assert answer.status_code == 400
    assert answer.json()["where"] == "geometry"
    assert "Self-intersection" in answer.json()["error"]


def test_garbage_in_a_known_wrapper_is_a_400_not_a_500(world):
    broken_zip = upload("field.kmz", b"PK\x03\x04 this is not really a zip")

    answer = world.client(world.owner).post(FIELDS, {"file": broken_zip}, format="multipart")

    assert answer.status_code == 400


def test_a_refused_upload_is_recorded_as_an_event_once(world):
    from vehicles.models import Event

    url = f"/api/v1/farms/{world.farm_a.slug}/routes/upload"
    for _ in range(2):  # the farmer tries the same bad file twice
        bad = SimpleUploadedFile("rows.csv", b"lat,lon\n91.2,10.6\n60.87,10.61\n")
        assert world.client(world.operator).post(url, {"file": bad}).status_code == 400
    event = Event.objects.get(farm=world.farm_a, kind="import_failed")
    assert event.message.startswith("rows.csv: row 2: latitude 91.2 is out of range")


REAL = FILES / "real"


def teigar() -> bytes:
    ring = [
        [10.611, 60.871],
        [10.612, 60.871],
        [10.612, 60.8715],
        [10.611, 60.8715],
        [10.611, 60.871],
    ]
    features = [
        {
            "type": "Feature",
            "properties": {"name": name},
            "geometry": {"type": "Polygon", "coordinates": [[[x + i * 0.002, y] for x, y in ring]]},
        }
        for i, name in enumerate(("Nordteigen", "Midtteigen", "Sørteigen"))
    ]
    return json.dumps({"type": "FeatureCollection", "features": features}).encode()


def test_a_preview_of_several_fields_lists_each_with_its_boundary_and_saves_nothing(world):
    answer = world.client(world.operator).post(
        FIELDS, {"file": upload("teigar.geojson", teigar()), "preview": "1"}, format="multipart"
    )

    assert answer.status_code == 200
    body = answer.json()
    assert body["names"] == ["Nordteigen", "Midtteigen", "Sørteigen"]
    assert [f["name"] for f in body["fields"]] == body["names"]
    assert all(f["field"] is None and f["boundary"]["type"] == "Polygon" for f in body["fields"])
    assert not Field.objects.filter(name__endswith="teigen").exists()


def test_saving_the_ticked_fields_makes_those_and_no_others(world):
    form = {"file": upload("teigar.geojson", teigar()), "feature": ["Sørteigen", "Nordteigen"]}

    answer = world.client(world.operator).post(FIELDS, form, format="multipart")

    assert answer.status_code == 201
    saved = [f["field"]["name"] for f in answer.json()["fields"]]
    assert saved == ["Nordteigen", "Sørteigen"]  # in the file's order
    assert set(Field.objects.filter(name__endswith="teigen").values_list("name", flat=True)) == {
        "Nordteigen",
        "Sørteigen",
    }


def test_a_field_name_the_farm_has_is_a_400_naming_both_and_saves_none(world):
    world.client(world.operator).post(
        FIELDS,
        {"file": upload("t.geojson", teigar()), "feature": ["Midtteigen"]},
        format="multipart",
    )

    answer = world.client(world.operator).post(
        FIELDS, {"file": upload("t.geojson", teigar())}, format="multipart"
    )

    assert answer.status_code == 400
    assert answer.json()["where"] == "name"
    assert "'Midtteigen' (feature 2 ('Midtteigen'))" in answer.json()["error"]
    assert "the farm's field 'Midtteigen'" in answer.json()["error"]
    assert Field.objects.filter(name__endswith="teigen").count() == 1


def test_a_field_not_in_the_file_is_a_400_listing_the_files_fields(world):
    answer = world.client(world.operator).post(
        FIELDS,
        {"file": upload("t.geojson", teigar()), "feature": ["Vestteigen"]},
        format="multipart",
    )

    assert answer.status_code == 400
    assert answer.json()["where"] == "feature"
    assert "'Nordteigen', 'Midtteigen', 'Sørteigen'" in answer.json()["error"]


def test_a_file_of_several_lines_offers_them_and_one_is_picked_by_its_name(world):
    gpx = (
        b'<gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1">'
        b'<rte><name>To the field</name><rtept lat="60.8701" lon="10.6101"/>'
        b'<rtept lat="60.8703" lon="10.6104"/></rte>'
        b'<rte><name>Back home</name><rtept lat="60.8703" lon="10.6104"/>'
        b'<rtept lat="60.8701" lon="10.6101"/></rte></gpx>'
    )

    preview = world.client(world.operator).post(
        ROUTES, {"file": upload("two.gpx", gpx), "preview": "1"}, format="multipart"
    )
    saved = world.client(world.operator).post(
        ROUTES, {"file": upload("two.gpx", gpx), "feature": "Back home"}, format="multipart"
    )

    assert preview.json()["lines"] == ["To the field", "Back home"]
    assert preview.json()["points"][0] == [60.8701, 10.6101]
    assert saved.status_code == 201
    assert saved.json()["route"]["name"] == "Back home"
    assert saved.json()["points"][0] == [60.8703, 10.6104]
