"""One test per validation error; each checks that the message names the place."""

import json

import pytest
from shapely.geometry import box

from tasks.formats import FileProblem, Limits, read_field, read_route
from tasks.formats.validate import check_inside


def problem_of(reader, data: bytes, **kwargs) -> FileProblem:
    with pytest.raises(FileProblem) as caught:
        reader(data, **kwargs)
    return caught.value


def test_a_latitude_out_of_range_names_the_row():
    problem = problem_of(read_route, b"lat,lon\n60.87,10.61\n91.2,10.61\n")

    assert str(problem) == "row 3: latitude 91.2 is out of range (-90..90)"


def test_a_longitude_out_of_range_names_the_feature():
    line = {"type": "LineString", "coordinates": [[10.61, 60.87], [190.5, 60.87]]}
    problem = problem_of(read_route, json.dumps(line).encode())

    assert str(problem) == "geometry, coordinate 2: longitude 190.5 is out of range (-180..180)"


def test_a_field_corner_out_of_range_names_the_feature():
    ring = [[10.61, 60.87], [10.62, 60.87], [10.62, 95.0], [10.61, 60.87]]
    polygon = {
        "type": "Feature",
        "properties": {},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    problem = problem_of(read_field, json.dumps(polygon).encode())

    assert str(problem) == "feature 1: latitude 95 is out of range (-90..90)"


def test_one_waypoint_is_not_a_route_and_names_it():
    problem = problem_of(read_route, b"lat,lon\n60.87,10.61\n")

    assert str(problem) == "row 2: a route needs at least two waypoints; found 1"


def test_repeats_of_one_place_are_still_one_waypoint():
    problem = problem_of(read_route, b"lat,lon\n60.87,10.61\n60.87,10.61\n60.87,10.61\n")

    assert "at least two waypoints; found 1" in problem.message


def test_a_jump_longer_than_the_limit_names_both_waypoints():
    wpl = (
        b"QGC WPL 110\r\n"
        b"1\t0\t3\t16\t0\t0\t0\t0\t60.8701\t10.6101\t0\t1\r\n"
        b"2\t0\t3\t16\t0\t0\t0\t0\t60.8703\t10.6104\t0\t1\r\n"
        b"3\t0\t3\t16\t0\t0\t0\t0\t60.8803\t10.6104\t0\t1\r\n"
    )
    problem = problem_of(read_route, wpl)

    assert problem.where == "line 4"
    assert problem.message.startswith("this waypoint is 1,112 m from the one before it (line 3)")
    assert "500 m" in problem.message


def test_the_jump_limit_can_be_set():
    data = b"lat,lon\n60.8701,10.6101\n60.8703,10.6104\n"

    assert str(problem_of(read_route, data, limits=Limits(max_jump_m=10))).startswith("row 3: ")


def test_too_many_points_are_refused_with_the_limit():
    rows = "".join(f"60.{8700 + i},10.6101\n" for i in range(6))
    problem = problem_of(read_route, f"lat,lon\n{rows}".encode(), limits=Limits(max_points=5))

    assert problem.message == "the file has 6 points; the limit is 5"


def test_a_file_over_the_size_limit_is_refused_before_reading():
    problem = problem_of(
        read_route, b"lat,lon\n" + b"60.87,10.61\n" * 200, limits=Limits(max_bytes=1000)
    )

    assert problem.message == "the file is 0.0 MB; the limit is 0.0 MB"


def test_a_route_outside_the_farm_names_the_first_waypoint_outside():
    route = read_route(
        b"lat,lon\n60.8701,10.6101\n60.8703,10.6104\n60.8900,10.6104\n",
        limits=Limits(max_jump_m=5000),
    )
    farm = box(10.60, 60.86, 10.62, 60.88)

    with pytest.raises(FileProblem) as caught:
        check_inside(route.points, route.places, farm)

    assert str(caught.value) == "row 4: waypoint (60.890000, 10.610400) is outside the farm"


def test_a_bow_tie_boundary_is_refused_with_the_reason():
    ring = [[10.61, 60.87], [10.62, 60.88], [10.62, 60.87], [10.61, 60.88], [10.61, 60.87]]
    feature = {
        "type": "Feature",
        "properties": {"name": "Bow"},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    problem = problem_of(read_field, json.dumps(feature).encode())

    assert problem.where == "feature 1 ('Bow')"
    assert problem.message.startswith("the boundary is not a valid polygon (Self-intersection")


def test_a_self_touching_boundary_is_repaired_and_keeps_its_area():
    # Two triangular lobes that touch at one point: the ring passes (10.615, 60.875) twice.
    ring = [
        [10.61, 60.87],
        [10.615, 60.875],
        [10.62, 60.87],
        [10.62, 60.88],
        [10.615, 60.875],
        [10.61, 60.88],
        [10.61, 60.87],
    ]
    field = read_field(json.dumps({"type": "Polygon", "coordinates": [ring]}).encode())

    assert field.boundary.is_valid
    assert field.warnings[0].startswith("geometry: the boundary was repaired (")
    assert field.area_ha == pytest.approx(30.3, rel=0.02)  # two triangles, half the box


def test_a_boundary_of_two_corners_is_refused():
    ring = [[10.61, 60.87], [10.62, 60.87], [10.61, 60.87]]
    problem = problem_of(
        read_field, json.dumps({"type": "Polygon", "coordinates": [ring]}).encode()
    )

    assert str(problem) == "geometry: a boundary needs at least three distinct corners"
