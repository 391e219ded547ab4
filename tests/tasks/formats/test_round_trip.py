"""Export a route to every format and import it back: the same points within 1e-7°."""

import pytest

from tasks.formats import EXPORT_FORMATS, read_route, write_route

POINTS = [
    (60.870112345678, 10.610198765432),
    (60.870398765432, 10.610512345678),
    (60.870701234567, 10.610876543210),
    (60.871000000001, 10.611299999999),
]
SPEEDS = [1.5, None, 2.25, 2.0]


@pytest.mark.parametrize("fmt", sorted(EXPORT_FORMATS))
def test_a_route_comes_back_to_the_same_points(fmt):
    data = write_route(POINTS, SPEEDS, fmt, "Barley north & south")

    route = read_route(data, f"export.{EXPORT_FORMATS[fmt][1]}")

    assert route.format == fmt
    assert len(route.points) == len(POINTS)
    for (lat, lon), (lat0, lon0) in zip(route.points, POINTS, strict=True):
        assert abs(lat - lat0) < 1e-7 and abs(lon - lon0) < 1e-7


@pytest.mark.parametrize("fmt", sorted(EXPORT_FORMATS))
def test_speeds_come_back_in_every_format(fmt):
    # GPX 1.1 route points have no <speed>: Garmin's TrackPointExtension v2 carries it;
    # KML keeps them in the placemark's ExtendedData.
    route = read_route(write_route(POINTS, SPEEDS, fmt, "r"))

    assert route.speeds == SPEEDS


@pytest.mark.parametrize("fmt", ["gpx", "kml", "geojson"])
def test_the_name_comes_back_where_the_format_has_one(fmt):
    route = read_route(write_route(POINTS, SPEEDS, fmt, "Barley north & south"))

    assert route.name == "Barley north & south"


def test_a_route_without_speeds_comes_back_without_speeds():
    for fmt in EXPORT_FORMATS:
        assert read_route(write_route(POINTS, None, fmt, "r")).speeds is None


def test_a_recorded_drive_is_a_gpx_track_with_times():
    from datetime import UTC, datetime, timedelta

    start = datetime(2023, 5, 10, 8, 12, tzinfo=UTC)
    times = [start + timedelta(seconds=10 * i) for i in range(len(POINTS))]
    data = write_route(POINTS, [1.0, 1.1, 1.2, 1.3], "gpx", "Alsvinn", times=times)

    assert b"<trk>" in data and b"2023-05-10T08:12:10" in data
    assert read_route(data).speeds == [1.0, 1.1, 1.2, 1.3]


def test_an_unknown_export_format_is_refused():
    with pytest.raises(ValueError, match="unknown export format 'shp'"):
        write_route(POINTS, None, "shp", "r")
