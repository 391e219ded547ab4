import json

import pytest

from tasks.formats import FileProblem, read_route

A, B, C = (60.8701, 10.6101), (60.8703, 10.6104), (60.8705, 10.6108)


def test_mission_planner_file_skips_home_takeoff_and_rtl_and_keeps_the_speed(file_bytes):
    data = file_bytes("mission.waypoints")
    assert b"\t" in data and b"\r\n" in data

    route = read_route(data, "mission.waypoints")

    assert route.format == "qgc-wpl"
    assert route.points == [A, B, C]
    assert route.speeds == [None, 2.5, 2.5]
    assert route.places == ["line 4", "line 6", "line 7"]


def test_every_skipped_row_is_a_warning_naming_its_line(file_bytes):
    warnings = read_route(file_bytes("mission.waypoints")).warnings

    assert "line 2: the home position (row 0) is not a waypoint; skipped" in warnings
    assert "line 3: NAV_TAKEOFF is not a waypoint; skipped" in warnings
    assert any(w.startswith("line 5: DO_CHANGE_SPEED") for w in warnings)
    assert "line 8: NAV_RETURN_TO_LAUNCH is not a waypoint; skipped" in warnings
    assert "altitudes are ignored; a ground vehicle follows the ground" in warnings


def test_a_qgroundcontrol_plan_takes_its_simple_items(file_bytes):
    route = read_route(file_bytes("mission.plan"), "mission.plan")

    assert route.format == "qgc-plan"
    assert route.points == [A, B, C]
    assert route.speeds == [None, 1.8, 1.8]
    assert route.places == ["mission item 1", "mission item 3", "mission item 4"]


def test_a_survey_in_a_plan_gives_its_generated_waypoints():
    item = {"type": "SimpleItem", "command": 16, "frame": 3}
    plan = {
        "fileType": "Plan",
        "mission": {
            "items": [
                {
                    "type": "ComplexItem",
                    "complexItemType": "survey",
                    "TransectStyleComplexItem": {
                        "Items": [
                            {**item, "params": [0, 0, 0, None, lat, lon, 30]} for lat, lon in (A, B)
                        ]
                    },
                }
            ]
        },
    }
    route = read_route(json.dumps(plan).encode(), "survey.plan")

    assert route.points == [A, B]
    assert route.places == ["mission item 1, item 1", "mission item 1, item 2"]


def test_a_local_frame_in_metres_is_refused_at_its_line():
    wpl = (
        b"QGC WPL 110\n"
        b"0\t1\t0\t16\t0\t0\t0\t0\t60.87\t10.61\t0\t1\n"
        b"1\t0\t1\t16\t0\t0\t0\t0\t12.5\t4.0\t0\t1\n"
    )
    with pytest.raises(FileProblem) as caught:
        read_route(wpl)

    assert caught.value.where == "line 3"
    assert "local frame" in caught.value.message


def test_a_short_row_names_its_line():
    with pytest.raises(FileProblem, match="line 2: a waypoint line needs 12 columns; found 4"):
        read_route(b"QGC WPL 110\n1\t0\t3\t16\n")
