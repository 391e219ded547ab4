import json

import pytest

from tasks.formats import FileProblem, read_field, read_route

A, B, C = (60.8701, 10.6101), (60.8703, 10.6104), (60.8705, 10.6108)


def test_points_are_driven_in_their_seq_order_not_the_files(file_bytes):
    route = read_route(file_bytes("route_points.geojson"), "waypoints.geojson")

    assert route.format == "geojson"
    assert route.points == [A, B, C]
    assert route.speeds == [None, None, 2.0]
    assert route.places[0] == "feature 2 ('A')"


def test_a_linestring_feature_with_altitudes_is_a_route(file_bytes):
    route = read_route(file_bytes("route_line.geojson"))

    assert route.points[:3] == [A, B, C]
    assert len(route.points) == 4


def test_a_bare_multipoint_is_a_route(file_bytes):
    assert read_route(file_bytes("route_multipoint.geojson")).points == [A, B, C]


def test_a_polygon_with_a_hole_keeps_the_hole(file_bytes):
    field = read_field(file_bytes("field_hole.geojson"))

    assert field.format == "geojson"
    assert len(field.boundary.interiors) == 1
    # 272 m x 222 m less a 27 m x 33 m stone heap
    assert field.area_ha == pytest.approx(5.96, abs=0.02)


def test_a_multipolygon_is_one_field_of_two_parts(file_bytes):
    field = read_field(file_bytes("field_multi.geojson"))

    assert field.boundary.geom_type == "MultiPolygon"
    assert field.area_ha == pytest.approx(2.42, abs=0.02)


def test_a_route_file_offered_as_a_field_says_what_it_holds(file_bytes):
    with pytest.raises(FileProblem, match="a field needs a Polygon or MultiPolygon; .*LineString"):
        read_field(file_bytes("route_line.geojson"))


def test_a_point_without_latitude_names_the_feature():
    document = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Point", "coordinates": [10.6, 60.8]},
            },
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Point", "coordinates": [10.6]},
            },
        ],
    }
    with pytest.raises(FileProblem) as caught:
        read_route(json.dumps(document).encode())

    assert caught.value.where == "feature 2"


def test_a_multilinestring_is_joined_into_one_route_with_a_warning():
    geometry = {
        "type": "MultiLineString",
        "coordinates": [[[10.6101, 60.8701], [10.6104, 60.8703]], [[10.6108, 60.8705]]],
    }
    route = read_route(json.dumps(geometry).encode())

    assert route.points == [A, B, C]
    assert route.warnings == ["the 2 lines of geometry are joined into one route"]
    assert route.places[2] == "geometry, line 2, coordinate 1"
