import json
from pathlib import Path

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from tasks.models import Route

FILES = Path(__file__).resolve().parent / "files"


def run(*args) -> dict:
    from io import StringIO

    out = StringIO()
    call_command("import_route", *map(str, args), stdout=out)
    return json.loads(out.getvalue())


def test_it_imports_a_mission_planner_file_and_prints_json(world):
    result = run(FILES / "mission.waypoints", "--farm", "farm-a", "--name", "Spray", "--json")

    assert result["waypoints"] == 3
    assert result["format"] == "qgc-wpl"
    assert result["length_m"] == pytest.approx(58.6, abs=0.5)
    assert "line 3: NAV_TAKEOFF is not a waypoint; skipped" in result["warnings"]
    route = Route.objects.get(farm=world.farm_a, name="Spray")
    assert route.points[0] == [60.8701, 10.6101]
    assert route.speeds == [None, 2.5, 2.5]
    assert (route.source_name, route.source_format) == ("mission.waypoints", "qgc-wpl")


def test_without_a_name_the_route_is_named_from_the_file(world):
    run(FILES / "route.gpx", "--farm", "farm-a", "--json")

    assert Route.objects.filter(farm=world.farm_a, name="To the barley field").exists()


def test_a_second_import_of_one_file_gets_a_numbered_name(world):
    run(FILES / "route_tabs.csv", "--farm", "farm-a", "--json")
    second = run(FILES / "route_tabs.csv", "--farm", "farm-a", "--json")

    assert second["name"] == "route_tabs (2)"


def test_a_route_for_going_to_a_field_is_kept_with_its_purpose_and_field(world):
    run(
        FILES / "route.kml",
        "--farm",
        "farm-a",
        "--purpose",
        "to_field",
        "--field",
        world.field.name,
        "--json",
    )

    route = Route.objects.get(farm=world.farm_a, purpose="to_field")
    assert route.field == world.field


def test_a_bad_file_is_refused_with_the_place_and_stores_nothing(world, tmp_path):
    bad = tmp_path / "rows.csv"
    bad.write_bytes(b"lat;lon\r\n60,8701;10,6101\r\n91,2;10,6104\r\n")
    before = Route.objects.count()

    # CommandError is what manage.py turns into exit status 1 and the message on stderr.
    # (run_from_argv would close the test's database connection, so it is not used here.)
    with pytest.raises(CommandError, match=r"rows.csv: row 3: latitude 91.2 is out of range"):
        run(bad, "--farm", "farm-a")
    assert Route.objects.count() == before


def test_a_route_outside_the_farm_is_refused(world, tmp_path):
    far = tmp_path / "far.csv"
    # The farm's fence is 0.01° around 60.8707 N: the last row is 33 m beyond it.
    far.write_text("lat,lon\n60.8707,10.6108\n60.874,10.6108\n60.8775,10.6108\n60.881,10.6108\n")

    with pytest.raises(
        CommandError, match=r"row 5: waypoint \(60.881000, 10.610800\) is outside the farm"
    ):
        run(far, "--farm", "farm-a")


def test_an_unknown_farm_is_an_error(world):
    with pytest.raises(CommandError, match="no farm with the slug 'nowhere'"):
        run(FILES / "route.gpx", "--farm", "nowhere")


def test_a_file_over_the_limit_is_refused_before_reading(world, settings):
    settings.UPLOAD_MAX_BYTES = 100

    with pytest.raises(CommandError, match="the limit is 0.0 MB"):
        run(FILES / "route.gpx", "--farm", "farm-a")
