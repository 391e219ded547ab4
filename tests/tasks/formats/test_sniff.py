import io
import zipfile

import pytest

from tasks.formats import FileProblem, Limits, read_route, sniff


@pytest.mark.parametrize(
    "name, expected",
    [
        ("route.kml", "kml"),
        ("route.kmz", "kmz"),
        ("route.gpx", "gpx"),
        ("route_points.geojson", "geojson"),
        ("mission.waypoints", "qgc-wpl"),
        ("mission.plan", "qgc-plan"),
        ("TASKDATA.XML", "isoxml"),
        ("route_tabs.csv", "csv"),
        ("field_shp.zip", "shapefile"),
    ],
)
def test_the_content_decides_not_the_name(file_bytes, name, expected):
    assert sniff(file_bytes(name), "export.txt") == expected


def test_a_kml_saved_as_xml_is_read_as_kml(file_bytes):
    assert read_route(file_bytes("route.kml"), "route.xml").format == "kml"


def test_an_empty_file_is_refused():
    with pytest.raises(FileProblem, match="the file is empty"):
        read_route(b"  \r\n", "route.csv")


def test_an_unknown_file_lists_what_is_accepted():
    with pytest.raises(FileProblem) as caught:
        read_route(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "field.png")

    assert "'field.png' is not a file kind the product knows" in caught.value.message
    assert "GPX" in caught.value.message


def test_a_zip_of_something_else_says_what_it_holds():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("notes.docx", b"...")

    with pytest.raises(FileProblem, match="it holds: notes.docx"):
        read_route(buffer.getvalue(), "route.kmz")


def test_json_that_is_no_geojson_or_plan_is_refused():
    with pytest.raises(FileProblem, match="neither GeoJSON nor a QGroundControl"):
        read_route(b'{"waypoints": []}', "route.json")


def test_a_field_file_given_as_a_route_says_so(file_bytes):
    with pytest.raises(FileProblem, match="holds field boundaries, not a route"):
        read_route(file_bytes("field_shp.zip"))


def test_a_zip_bomb_is_refused_before_it_unpacks():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("doc.kml", b"<kml>" + b" " * 200_000 + b"</kml>")
    assert len(buffer.getvalue()) < 2_000

    with pytest.raises(FileProblem, match="'doc.kml' in the zip file unpacks to more than 0.1 MB"):
        read_route(buffer.getvalue(), "bomb.kmz", limits=Limits(max_bytes=100_000))
