"""GET /api/v1/vehicles/<id>/track.gpx (or track/?format=gpx): every recorded position as
GPX 1.0 with speeds, streamed, readable by gpxpy; members of the farm only; bad parameters a 400."""

from datetime import UTC, datetime, timedelta

import gpxpy
import pytest
from asgiref.sync import sync_to_async
from channels.testing import ApplicationCommunicator
from django.conf import settings
from django.contrib.auth import BACKEND_SESSION_KEY, HASH_SESSION_KEY, SESSION_KEY
from django.contrib.sessions.backends.db import SessionStore

from fleet.asgi import application
from vehicles import tracks
from vehicles.models import TelemetrySample

URL = "/api/v1/vehicles/"
START = datetime(2026, 12, 12, 8, 0, tzinfo=UTC)


def drive(vehicle, count: int, start: datetime = START) -> None:
    TelemetrySample.objects.bulk_create(
        [
            TelemetrySample(
                vehicle=vehicle,
                boot_id="boot-0001",
                seq=n,
                t=start + timedelta(milliseconds=100 * n),
                lat=60.87 + n * 1e-6,
                lon=10.61 + (n % 50) * 1e-6,
                speed=1.5,
            )
            for n in range(count)
        ]
    )
    TelemetrySample.objects.create(
        vehicle=vehicle,
        boot_id="boot-0001",
        seq=count,
        t=start + timedelta(hours=2),
        lat=None,
        lon=None,
    )


def body_of(response) -> str:
    return b"".join(response.streaming_content).decode()


def test_a_viewer_exports_the_range_as_gpx_that_gpxpy_reads_back(world):
    world.robot.name = 'Als & <vinn> "2"'
    world.robot.save(update_fields=["name"])
    drive(world.robot, 5000)
    start, end = START + timedelta(seconds=10), START + timedelta(seconds=309.95)

    response = world.client(world.viewer).get(
        f"{URL}{world.robot.id}/track.gpx", {"start": start.isoformat(), "end": end.isoformat()}
    )

    assert response.status_code == 200 and response.streaming
    assert response["Content-Type"] == "application/gpx+xml"
    assert response["Content-Disposition"] == 'attachment; filename="als-vinn-2-20261212-0800.gpx"'
    gpx = gpxpy.parse(body_of(response))
    assert gpx.name == 'Als & <vinn> "2"' and gpx.tracks[0].name == gpx.name
    points = gpx.tracks[0].segments[0].points
    assert len(points) == 3000  # 10 Hz from 8:00:10 to 8:05:09.9, both ends included
    assert points[0].time == start and points[-1].time == START + timedelta(seconds=309.9)
    assert all(
        b.time - a.time == timedelta(milliseconds=100)
        for a, b in zip(points, points[1:], strict=False)
    )
    first = TelemetrySample.objects.get(vehicle=world.robot, seq=100)
    assert (points[0].latitude, points[0].longitude) == (first.lat, first.lon)


def test_a_name_with_a_control_character_still_makes_readable_gpx(world):
    world.robot.name = "Als\x01vinn\x1b"
    world.robot.save(update_fields=["name"])
    drive(world.robot, 10)
    response = world.client(world.viewer).get(f"{URL}{world.robot.id}/track.gpx")
    gpx = gpxpy.parse(body_of(response))
    assert gpx.name == "Alsvinn" and len(gpx.tracks[0].segments[0].points) == 10


def test_format_gpx_without_a_range_is_every_position(world):
    drive(world.robot, 2500)
    response = world.client(world.owner).get(f"{URL}{world.robot.id}/track/", {"format": "gpx"})
    assert response.status_code == 200
    points = gpxpy.parse(body_of(response)).tracks[0].segments[0].points
    assert len(points) == 2500  # the sample without a position is left out


def test_an_empty_range_is_an_empty_track(world):
    response = world.client(world.viewer).get(f"{URL}{world.robot.id}/track.gpx")
    assert response.status_code == 200
    assert gpxpy.parse(body_of(response)).tracks[0].segments[0].points == []


def test_another_farms_vehicle_is_a_404_as_gpx_and_as_json(world):
    drive(world.robot, 10)
    for path in ("track.gpx", "track/?format=gpx", "track/"):
        response = world.client(world.outsider).get(f"{URL}{world.robot.id}/{path}")
        assert response.status_code == 404
        assert response["Content-Type"] == "application/json"
        assert "error" in response.json()


@pytest.mark.parametrize(
    ("query", "field"),
    [
        ({"start": "yesterday"}, "start"),
        ({"end": "2026-12-12T08:00:00"}, "end"),  # no zone
        ({"start": "2026-12-12T09:00:00Z", "end": "2026-12-12T08:00:00Z"}, "end"),
        ({"max_points": "many"}, "max_points"),
        ({"format": "kml"}, "format"),
    ],
)
def test_a_bad_parameter_is_a_400_that_names_it(world, query, field):
    path = "track/" if "format" in query else "track.gpx"
    response = world.client(world.viewer).get(f"{URL}{world.robot.id}/{path}", query)
    assert response.status_code == 400
    assert response["Content-Type"] == "application/json"
    assert response.json()["field"] == field


def test_an_unknown_suffix_is_a_400_naming_the_format(world):
    response = world.client(world.viewer).get(f"{URL}{world.robot.id}/track.kmz")
    assert response.status_code == 400 and response.json()["field"] == "format"


def test_the_json_track_is_unchanged_beside_it(world):
    drive(world.robot, 100)
    answer = world.client(world.viewer).get(f"{URL}{world.robot.id}/track/").json()
    assert len(answer) == 100 and set(answer[0]) == {"t", "lat", "lon"}
    assert answer[0]["t"] == "2026-12-12T08:00:00.000Z"


@pytest.mark.django_db(transaction=True)
async def test_under_asgi_the_file_goes_out_in_chunks_as_rows_are_read(world):
    await sync_to_async(drive)(world.robot, 3 * tracks.GPX_POINTS + 10)
    session = SessionStore()
    session[SESSION_KEY] = str(world.viewer.pk)
    session[BACKEND_SESSION_KEY] = "django.contrib.auth.backends.ModelBackend"
    session[HASH_SESSION_KEY] = world.viewer.get_session_auth_hash()
    await sync_to_async(session.create)()
    scope = {
        "type": "http",
        "http_version": "1.1",
        "method": "GET",
        "scheme": "http",
        "path": f"{URL}{world.robot.id}/track.gpx",
        "raw_path": b"",
        "query_string": b"",
        "root_path": "",
        "server": ("testserver", 80),
        "client": ("127.0.0.1", 1),
        "headers": [
            (b"host", b"testserver"),
            (b"cookie", f"{settings.SESSION_COOKIE_NAME}={session.session_key}".encode()),
        ],
    }
    app = ApplicationCommunicator(application, scope)
    await app.send_input({"type": "http.request", "body": b"", "more_body": False})
    start = await app.receive_output(timeout=10)
    assert start["status"] == 200, start
    chunks = []
    while True:
        message = await app.receive_output(timeout=10)
        chunks.append(message.get("body", b""))
        if not message.get("more_body"):
            break
    assert len([c for c in chunks if c]) >= 4  # the head, three full chunks, the tail
    points = gpxpy.parse(b"".join(chunks).decode()).tracks[0].segments[0].points
    assert len(points) == 3 * tracks.GPX_POINTS + 10
    assert points[-1].time == START + timedelta(milliseconds=100 * (len(points) - 1))
