"""/api/v1/work/: the work records, farm by farm, with filters and CSV; the implement's
width on a vehicle and a task; the swath pieces the map draws."""

import csv
import io
from datetime import UTC, datetime, timedelta

import pytest

from tasks.work import tracker
from tests.tasks.work_drive import rows_drive, store

URL = "/api/v1/work/"
START = datetime(2026, 12, 18, 9, 0, tzinfo=UTC)


@pytest.fixture
def worked(world):
    tracker._rasters.clear()
    world.robot.implement_width_m = 6.0
    world.robot.battery_capacity_kwh = 40.0
    world.robot.save()
    store(world.robot, rows_drive(world.field, 6.0, rows=4, first_row=2), START)
    tracker.update_all(now=START + timedelta(hours=1))
    return world


def test_a_member_lists_the_records_with_every_field(worked):
    answer = worked.client(worked.viewer).get(URL)
    assert answer.status_code == 200
    (record,) = answer.json()["results"]
    for name in (
        "id",
        "task",
        "field",
        "day",
        "vehicle",
        "worked_area_ha",
        "share_of_field",
        "overlap_ha",
        "distance_m",
        "worked_distance_m",
        "battery_used_pct",
        "energy_kwh",
        "exports",
    ):
        assert name in record
    assert record["task"] is None and record["field"] == worked.field.id
    assert record["vehicle"] == worked.robot.id and record["day"] == "2026-12-18"
    assert 0 < record["share_of_field"] < 1
    assert record["energy_kwh"] == pytest.approx(record["battery_used_pct"] / 100 * 40)
    assert record["exports"]["isoxml"] == f"{URL}{record['id']}/export?format=isoxml"


def test_nothing_of_farm_a_reaches_farm_b(worked):
    outsider = worked.client(worked.outsider)
    assert outsider.get(URL).json()["results"] == []
    record_id = worked.client(worked.owner).get(URL).json()["results"][0]["id"]
    assert outsider.get(f"{URL}{record_id}/").status_code == 404
    assert outsider.get(f"{URL}{record_id}/export?format=geojson").status_code == 404
    assert outsider.get(f"{URL}areas/").json()["features"] == []


def test_the_filters_narrow_the_list(worked):
    client = worked.client(worked.owner)
    field, robot = worked.field.id, worked.robot.id
    assert (
        len(
            client.get(URL, {"field": field, "vehicle": robot, "day": "2026-12-18"}).json()[
                "results"
            ]
        )
        == 1
    )
    assert client.get(URL, {"day": "2026-12-17"}).json()["results"] == []
    assert client.get(URL, {"vehicle": worked.tractor.id}).json()["results"] == []
    assert client.get(URL, {"task": 999}).json()["results"] == []
    assert (
        len(client.get(URL, {"day_from": "2026-12-18", "day_to": "2026-12-18"}).json()["results"])
        == 1
    )


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("day", "yesterday"),
        ("day", "2026-13-01"),
        ("field", "x"),
        ("vehicle", "-1"),
        ("kind", "year"),
    ],
)
def test_a_filter_that_means_nothing_is_a_400_naming_it(worked, name, value):
    answer = worked.client(worked.owner).get(URL, {name: value})
    assert answer.status_code == 400
    assert answer.json()["field"] == name


def test_the_list_as_csv(worked):
    answer = worked.client(worked.owner).get(URL, {"format": "csv"})
    assert answer.status_code == 200
    assert answer["Content-Type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(answer.content.decode())))
    assert len(rows) == 1
    assert rows[0]["field"] == "Storåker" and float(rows[0]["worked_area_ha"]) > 0


def test_an_unknown_format_is_a_400(worked):
    record_id = worked.client(worked.owner).get(URL).json()["results"][0]["id"]
    answer = worked.client(worked.owner).get(f"{URL}{record_id}/export?format=shp")
    assert answer.status_code == 400
    assert answer.json()["field"] == "format"


def test_the_map_gets_the_new_swaths_after_the_last_it_drew(worked):
    client = worked.client(worked.viewer)
    first = client.get(f"{URL}areas/", {"farm": "farm-a"}).json()
    assert first["type"] == "FeatureCollection" and first["features"]
    (totals,) = first["fields"]
    assert totals["field"] == worked.field.id and 0 < totals["share_covered"] < 1
    again = client.get(f"{URL}areas/", {"farm": "farm-a", "after": first["last"]}).json()
    assert again["features"] == [] and again["last"] == first["last"]


@pytest.mark.parametrize("width", [0, -1, 60.5, "wide"])
def test_an_implement_width_outside_0_to_60_m_is_a_400_naming_it(world, width):
    client = world.client(world.owner)
    answer = client.patch(
        f"/api/v1/vehicles/{world.robot.id}/", {"implement_width_m": width}, format="json"
    )
    assert answer.status_code == 400
    assert answer.json()["field"] == "implement_width_m"
    world.robot.refresh_from_db()
    assert world.robot.implement_width_m == 3.0


def test_the_owner_sets_the_implement(world):
    answer = world.client(world.owner).patch(
        f"/api/v1/vehicles/{world.robot.id}/",
        {"implement_name": "harrow", "implement_width_m": 6, "implement_offset_m": 0.5},
        format="json",
    )
    assert answer.status_code == 200
    assert (answer.json()["implement_width_m"], answer.json()["implement_name"]) == (6.0, "harrow")


@pytest.mark.parametrize("width", [0, -2, 61, True, "6"])
def test_a_task_width_outside_0_to_60_m_is_a_400_naming_it(world, width):
    answer = world.client(world.operator).post(
        "/api/v1/tasks/",
        {
            "vehicle": world.robot.id,
            "kind": "follow_waypoints",
            "params": {"route_id": world.route.id, "implement_width_m": width},
        },
        format="json",
    )
    assert answer.status_code == 400
    assert answer.json()["field"] == "implement_width_m"


def test_a_task_names_its_own_width(world):
    answer = world.client(world.operator).post(
        "/api/v1/tasks/",
        {
            "vehicle": world.robot.id,
            "kind": "follow_waypoints",
            "params": {"route_id": world.route.id, "implement_width_m": 4.5},
        },
        format="json",
    )
    assert answer.status_code == 201
    assert answer.json()["params"]["implement_width_m"] == 4.5
