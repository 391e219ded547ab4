import json
from datetime import UTC, datetime, timedelta

import pytest

from tasks.formats import read_route
from vehicles.models import TelemetrySample

POINTS = [
    [60.870112345678, 10.610198765432],
    [60.870398765432, 10.610512345678],
    [60.870701234567, 10.610876543210],
]


@pytest.fixture
def route(world):
    world.route.points = POINTS
    world.route.speeds = [1.5, None, 2.0]
    world.route.save()
    return world.route


@pytest.mark.parametrize(
    "fmt, content_type",
    [
        ("gpx", "application/gpx+xml"),
        ("kml", "application/vnd.google-earth.kml+xml"),
        ("geojson", "application/geo+json"),
        ("csv", "text/csv"),
    ],
)
def test_a_viewer_exports_a_route_that_imports_back_to_the_same_points(
    world, route, fmt, content_type
):
    answer = world.client(world.viewer).get(f"/api/v1/routes/{route.id}/export?format={fmt}")

    assert answer.status_code == 200
    assert answer["Content-Type"].startswith(content_type)
    assert answer["Content-Disposition"] == f'attachment; filename="row-1.{fmt}"'
    back = read_route(answer.content, f"row-1.{fmt}")
    for (lat, lon), (lat0, lon0) in zip(back.points, POINTS, strict=True):
        assert abs(lat - lat0) < 1e-7 and abs(lon - lon0) < 1e-7


def test_an_unknown_format_is_a_400_naming_the_parameter(world, route):
    answer = world.client(world.owner).get(f"/api/v1/routes/{route.id}/export?format=shp")

    assert answer.status_code == 400
    assert answer.json()["where"] == "format"


def test_another_farms_route_is_a_404(world):
    answer = world.client(world.outsider).get(f"/api/v1/routes/{world.route.id}/export?format=gpx")

    assert answer.status_code == 404


@pytest.fixture
def drive(world):
    start = datetime(2023, 5, 10, 8, 0, tzinfo=UTC)
    for i in range(5):
        TelemetrySample.objects.create(
            vehicle=world.robot,
            boot_id="b1",
            seq=i,
            t=start + timedelta(seconds=10 * i),
            lat=60.8701 + 0.0001 * i,
            lon=10.6101,
            speed=1.0 + 0.1 * i,
        )
    return start


def test_a_recorded_track_is_a_gpx_track_with_times_and_speeds(world, drive):
    answer = world.client(world.viewer).get(
        f"/api/v1/vehicles/{world.robot.id}/track/export?format=gpx"
        "&start=2023-05-10T08:00:05Z&end=2023-05-10T08:00:35Z"
    )

    assert answer.status_code == 200
    content = b"".join(answer.streaming_content)  # streamed: a track may be a day at 10 Hz
    assert b"<trk>" in content and b"2023-05-10T08:00:10" in content
    track = read_route(content)
    assert [round(lat, 4) for lat, _ in track.points] == [60.8702, 60.8703, 60.8704]
    assert track.speeds == pytest.approx([1.1, 1.2, 1.3])


def test_a_track_as_geojson_carries_its_times(world, drive):
    answer = world.client(world.owner).get(
        f"/api/v1/vehicles/{world.robot.id}/track/export?format=geojson"
    )

    properties = json.loads(answer.content)["features"][0]["properties"]
    assert properties["times"][0] == "2023-05-10T08:00:00+00:00"
    assert properties["name"] == "Alsvinn 2023-05-10 0800"


def test_a_bad_start_time_names_the_parameter(world, drive):
    answer = world.client(world.owner).get(
        f"/api/v1/vehicles/{world.robot.id}/track/export?format=csv&start=yesterday"
    )

    assert answer.status_code == 400
    assert answer.json()["where"] == "start"


def test_a_range_with_no_positions_says_so(world, drive):
    answer = world.client(world.owner).get(
        f"/api/v1/vehicles/{world.robot.id}/track/export?format=csv&start=2024-01-01T00:00:00Z"
    )

    assert answer.status_code == 400
    assert "no positions" in answer.json()["error"]


def test_another_farms_vehicle_track_is_a_404(world, drive):
    answer = world.client(world.outsider).get(
        f"/api/v1/vehicles/{world.robot.id}/track/export?format=gpx"
    )

    assert answer.status_code == 404


@pytest.mark.parametrize("fmt", ["gpx", "kml", "geojson", "csv"])
def test_a_name_with_a_control_character_still_exports_a_readable_file(world, route, fmt):
    route.name = "Row\x01 1"
    route.save(update_fields=["name"])
    answer = world.client(world.viewer).get(f"/api/v1/routes/{route.id}/export?format={fmt}")
    assert answer.status_code == 200
    assert len(read_route(answer.content, f"row-1.{fmt}").points) == len(POINTS)
