import pytest

from tasks.formats import FileProblem, read_field, read_route

A, B, C = (60.8701, 10.6101), (60.8703, 10.6104), (60.8705, 10.6108)


def test_a_google_earth_linestring_with_gx_namespaces_and_altitudes(file_bytes):
    route = read_route(file_bytes("route.kml"), "route.kml")

    assert route.format == "kml"
    assert route.points[:3] == [A, B, C]
    assert route.places[0] == "placemark 'Road to the barley field', coordinate 1"


def test_point_placemarks_in_old_kml_21_are_waypoints_named_by_placemark(file_bytes):
    route = read_route(file_bytes("points.kml"))

    assert route.points == [A, B, C]
    assert route.places == ["placemark 'Row 1'", "placemark 'Row 2'", "placemark 'Row 3'"]


def test_a_kmz_is_unzipped_and_its_doc_kml_read(file_bytes):
    route = read_route(file_bytes("route.kmz"), "route.kmz")

    assert route.format == "kmz"
    assert route.points[:3] == [A, B, C]


def test_a_kml_polygon_keeps_its_inner_boundary(file_bytes):
    field = read_field(file_bytes("field.kml"))

    assert len(field.boundary.interiors) == 1
    assert field.area_ha == pytest.approx(5.96, abs=0.02)


def test_a_kmz_field_reads_like_its_kml(file_bytes):
    assert read_field(file_bytes("field.kmz")).area_ha == pytest.approx(
        read_field(file_bytes("field.kml")).area_ha
    )


def test_a_latitude_out_of_range_names_the_placemark():
    kml = (
        b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>Row 4</name>'
        b"<LineString><coordinates>10.61,60.87 10.61,91.2</coordinates></LineString>"
        b"</Placemark></kml>"
    )
    with pytest.raises(FileProblem) as caught:
        read_route(kml)

    assert str(caught.value) == (
        "placemark 'Row 4', coordinate 2: latitude 91.2 is out of range (-90..90)"
    )


def test_a_kml_without_polygons_is_no_field(file_bytes):
    with pytest.raises(FileProblem, match="no Polygon placemarks"):
        read_field(file_bytes("route.kml"))


def test_a_recorded_gx_track_is_a_route(file_bytes):
    route = read_route(file_bytes("recorded_track.kml"))

    assert route.points == [A, B, C]
    assert route.places[2] == "placemark 'Morning drive', coordinate 3"
