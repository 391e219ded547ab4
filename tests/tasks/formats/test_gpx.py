import pytest

from tasks.formats import FileProblem, read_route

A, B, C = (60.8701, 10.6101), (60.8703, 10.6104), (60.8705, 10.6108)


def test_a_basecamp_route_wins_over_the_loose_waypoint(file_bytes):
    route = read_route(file_bytes("route.gpx"), "route.gpx")

    assert route.format == "gpx"
    assert route.points == [A, B, C]
    assert route.name == "To the barley field"
    assert route.warnings == ["1 separate waypoint(s) ignored; the file's lines are used"]
    assert route.places[1] == "route 1 ('To the barley field'), point 2"


def test_a_logged_track_joins_its_segments_and_keeps_gpx10_speeds(file_bytes):
    route = read_route(file_bytes("track.gpx"))

    assert len(route.points) == 4
    assert route.speeds == [1.4, 1.5, 1.6, 1.6]
    assert any(
        "the 2 segments of track 1" in w and "joined into one route" in w for w in route.warnings
    )


def test_bare_waypoints_are_a_route_in_file_order(file_bytes):
    route = read_route(file_bytes("waypoints.gpx"))

    assert route.points == [A, B, C]
    assert route.places[0] == "waypoint 1 ('Corner A')"


def test_a_gpx_with_nothing_in_it_says_so():
    empty = b'<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1"/>'
    with pytest.raises(FileProblem, match="no route, track or waypoints"):
        read_route(empty)


def test_broken_xml_names_its_line():
    broken = (
        b'<?xml version="1.0"?>\n<gpx version="1.1">\n<rte><rtept lat="60.1" lon="10.1">\n</gpx>'
    )
    with pytest.raises(FileProblem) as caught:
        read_route(broken, "route.gpx")

    assert caught.value.where.startswith("line ")
    assert "not well formed" in caught.value.message
