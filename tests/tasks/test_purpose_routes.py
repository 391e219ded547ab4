"""Uploaded routes by purpose are what Go to field and Go to charging station drive."""

from pathlib import Path

from django.core.files.uploadedfile import SimpleUploadedFile

from tasks import services

FILES = Path(__file__).resolve().parent / "files"
UPLOAD = "/api/v1/farms/farm-a/routes/upload"


def upload(world, name: str, **form) -> dict:
    file = SimpleUploadedFile(name, (FILES / name).read_bytes())
    answer = world.client(world.owner).post(UPLOAD, {"file": file, **form}, format="multipart")
    assert answer.status_code == 201, answer.json()
    return answer.json()


def test_go_to_charging_station_leaves_by_the_field_exit_then_takes_the_uploaded_route(world):
    upload(world, "route.kml", purpose="to_charging_station")
    world.robot.lat, world.robot.lon = world.field.centre()
    world.robot.save()

    task = services.dispatch(vehicle=world.robot, kind="go_to_charging_station")

    waypoints = task.params["waypoints"]
    assert waypoints[1] == [world.field.exit_lat, world.field.exit_lon]
    assert waypoints[2:6] == [
        [60.8701, 10.6101],
        [60.8703, 10.6104],
        [60.8705, 10.6108],
        [60.8707, 10.6112],
    ]
    assert waypoints[-1] == [world.charger.lat, world.charger.lon]


def test_go_to_field_drives_the_route_uploaded_for_that_field(world):
    upload(world, "route.gpx", purpose="to_field", field=world.field.id)

    task = services.dispatch(
        vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id}
    )

    assert task.params["waypoints"] == [[60.8701, 10.6101], [60.8703, 10.6104], [60.8705, 10.6108]]


def test_without_an_uploaded_route_a_plain_one_ends_at_the_fields_entry(world):
    task = services.dispatch(
        vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id}
    )

    assert task.params["waypoints"][-1] == [world.field.entry_lat, world.field.entry_lon]
