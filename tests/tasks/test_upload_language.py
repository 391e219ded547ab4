"""A refused file is explained in the farmer's language: Norwegian when the browser asks for it.

The same bad file through the real upload API, once with Accept-Language nb (or the
language cookie the page's switch sets) and once in English: the 400's error and the
place in the file ("rad 3", "linje 2", "stedsmerke 'Nord'") are the language's own,
and the English answer is unchanged.
"""

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile

from fleet.models import Field
from tasks.models import Route

ROUTES = "/api/v1/farms/farm-a/routes/upload"
FIELDS = "/api/v1/farms/farm-a/fields/upload"
NBSP = "\xa0"  # Norwegian groups thousands with a no-break space

CSV_OFF_THE_MAP = b"lat,lon\r\n60.8701,10.6101\r\n60.8702,200\r\n"
GPX_BAD_LATITUDE = (
    b'<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1">'
    b'<rte><name>Vei</name><rtept lat="60.87" lon="10.61"/><rtept lat="nord" lon="10.62"/>'
    b"</rte></gpx>"
)
MISSION_SHORT_LINE = b"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t60.87\t10.61\t0\t1\n1\t0\t3\t16\n"
KML_TWO_CORNERS = (
    b'<?xml version="1.0"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
    b"<Placemark><name>Nord</name><Polygon><outerBoundaryIs><LinearRing><coordinates>"
    b"10.61,60.87 10.62,60.87 10.61,60.87"
    b"</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></Document></kml>"
)
GEOJSON_LINE_ONLY = (
    b'{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {},'
    b' "geometry": {"type": "LineString", "coordinates": [[10.61, 60.87], [10.62, 60.87]]}}]}'
)

REFUSED = [
    pytest.param(
        ROUTES,
        "rows.csv",
        CSV_OFF_THE_MAP,
        ("longitude 200 is out of range (-180..180)", "row 3"),
        ("lengdegrad 200 er utenfor gyldig område (-180..180)", "rad 3"),
        id="csv route",
    ),
    pytest.param(
        ROUTES,
        "route.gpx",
        GPX_BAD_LATITUDE,
        ("latitude (lat) 'nord' is not a number", "route 1 ('Vei'), point 2"),
        ("breddegrad (lat) 'nord' er ikke et tall", "rute 1 ('Vei'), punkt 2"),
        id="gpx route",
    ),
    pytest.param(
        ROUTES,
        "mission.waypoints",
        MISSION_SHORT_LINE,
        ("a waypoint line needs 12 columns; found 4", "line 3"),
        ("en veipunktlinje trenger 12 kolonner; fant 4", "linje 3"),
        id="mission planner route",
    ),
    pytest.param(
        FIELDS,
        "field.kml",
        KML_TWO_CORNERS,
        ("a boundary needs at least three distinct corners", "placemark 'Nord'"),
        ("en grense trenger minst tre forskjellige hjørner", "stedsmerke 'Nord'"),
        id="kml field",
    ),
    pytest.param(
        FIELDS,
        "field.geojson",
        GEOJSON_LINE_ONLY,
        ("a field needs a Polygon or MultiPolygon; the file has LineString", ""),
        ("et jorde trenger en Polygon eller MultiPolygon; fila har LineString", ""),
        id="geojson field",
    ),
    pytest.param(
        FIELDS,
        "route.gpx",
        GPX_BAD_LATITUDE,
        ("a gpx file holds a route, not a field boundary", ""),
        ("en gpx-fil inneholder en rute, ikke en jordegrense", ""),
        id="route file as a field",
    ),
]


def post(world, url: str, name: str, data: bytes, **headers):
    upload = SimpleUploadedFile(name, data)
    client = world.client(world.operator)
    return client.post(url, {"file": upload}, format="multipart", **headers)


def refusal(answer) -> tuple[str, str]:
    assert answer.status_code == 400, answer.content
    body = answer.json()
    return body["error"], body["where"]


@pytest.mark.parametrize(("url", "name", "data", "english", "norwegian"), REFUSED)
def test_a_refused_file_is_explained_in_norwegian_when_the_browser_asks(
    world, url, name, data, english, norwegian
):
    routes, fields = Route.objects.count(), Field.objects.count()

    in_norwegian = post(world, url, name, data, HTTP_ACCEPT_LANGUAGE="nb")
    in_english = post(world, url, name, data, HTTP_ACCEPT_LANGUAGE="en")

    assert refusal(in_norwegian) == norwegian
    assert refusal(in_english) == english
    assert (Route.objects.count(), Field.objects.count()) == (routes, fields)


def test_the_language_cookie_of_the_page_switch_picks_norwegian_too(world):
    client = world.client(world.operator)
    client.cookies["fleet_language"] = "nb"
    upload = SimpleUploadedFile("rows.csv", CSV_OFF_THE_MAP)

    answer = client.post(ROUTES, {"file": upload}, format="multipart")

    assert refusal(answer) == ("lengdegrad 200 er utenfor gyldig område (-180..180)", "rad 3")


def test_a_count_in_a_norwegian_refusal_groups_its_thousands_the_norwegian_way(world, settings):
    settings.UPLOAD_MAX_POINTS = 1_000
    rows = "".join(f"{60.87 + i * 1e-6:.6f},10.61\r\n" for i in range(1_500))
    data = f"lat,lon\r\n{rows}".encode()

    in_norwegian = post(world, ROUTES, "long.csv", data, HTTP_ACCEPT_LANGUAGE="nb")
    in_english = post(world, ROUTES, "long.csv", data, HTTP_ACCEPT_LANGUAGE="en")

    assert refusal(in_norwegian) == (f"fila har 1{NBSP}500 punkter; grensen er 1{NBSP}000", "")
    assert refusal(in_english) == ("the file has 1,500 points; the limit is 1,000", "")


def test_a_file_of_unknown_kind_names_the_kinds_known_in_norwegian(world):
    answer = post(world, ROUTES, "notes.txt", b"just some words", HTTP_ACCEPT_LANGUAGE="nb")

    error, where = refusal(answer)
    assert error.startswith("'notes.txt' er ikke en filtype programmet kjenner (CSV med")
    assert where == ""


def test_a_broken_json_file_names_its_line_in_norwegian(world):
    broken = b'{"type": "FeatureCollection",\n "features": [\n  {"type": }\n]}'

    answer = post(world, FIELDS, "field.geojson", broken, HTTP_ACCEPT_LANGUAGE="nb")

    error, where = refusal(answer)
    assert error.startswith("fila er ikke gyldig JSON (")
    assert where == "linje 3"


def test_a_preview_warns_in_norwegian_too(world):
    with_pause = b"lat,lon,note\r\n60.8701,10.6101,\r\n,,pause\r\n60.8702,10.6102,\r\n"
    upload = SimpleUploadedFile("rows.csv", with_pause)

    answer = world.client(world.operator).post(
        ROUTES, {"file": upload, "preview": "1"}, format="multipart", HTTP_ACCEPT_LANGUAGE="nb"
    )

    assert answer.status_code == 200
    assert answer.json()["warnings"] == ["1 rad(er) uten posisjon hoppet over (rad 3)"]
