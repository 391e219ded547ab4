"""/api/v1/vehicles/: live state, management by owners, keys shown once, the track."""

from datetime import UTC, datetime, timedelta

from vehicles.models import TelemetrySample, Vehicle, VehicleKey

URL = "/api/v1/vehicles/"


def test_members_see_their_farms_vehicles_only(world):
    names = {v["name"] for v in world.client(world.viewer).get(URL).json()["results"]}
    assert names == {"Alsvinn", "Arvaker", "ACS"}
    outsider = {v["name"] for v in world.client(world.outsider).get(URL).json()["results"]}
    assert outsider == {"Robbie"}
    assert world.client(world.outsider).get(f"{URL}{world.robot.id}/").status_code == 404


def test_a_vehicle_lists_the_commands_its_kind_understands(world):
    robot = world.client(world.viewer).get(f"{URL}{world.robot.id}/").json()
    assert robot["commands"] == [
        "go_to_field",
        "follow_leader",
        "follow_waypoints",
        "go_to_charging_station",
        "stop",
    ]
    charger = world.client(world.viewer).get(f"{URL}{world.charger.id}/").json()
    assert charger["commands"] == ["plug_cable", "unplug_cable", "stop"]
    tractor = world.client(world.viewer).get(f"{URL}{world.tractor.id}/").json()
    assert tractor["commands"] == []


def test_only_owners_add_and_edit_vehicles(world):
    new = {"farm": "farm-a", "name": "Robot 2", "kind": "robot_tractor", "max_speed_mps": 2.0}
    assert world.client(world.operator).post(URL, new, format="json").status_code == 403
    assert world.client(world.outsider).post(URL, new, format="json").status_code == 400
    created = world.client(world.owner).post(URL, new, format="json")
    assert created.status_code == 201
    vehicle_id = created.json()["id"]
    patch = world.client(world.operator).patch(
        f"{URL}{vehicle_id}/", {"max_speed_mps": 3}, format="json"
    )
    assert patch.status_code == 403
    patch = world.client(world.owner).patch(
        f"{URL}{vehicle_id}/", {"max_speed_mps": 3}, format="json"
    )
    assert patch.status_code == 200 and Vehicle.objects.get(pk=vehicle_id).max_speed_mps == 3


def test_a_duplicate_name_or_bad_speed_is_a_clear_400(world):
    dup = {"farm": "farm-a", "name": "Alsvinn", "kind": "robot_tractor"}
    response = world.client(world.owner).post(URL, dup, format="json")
    assert response.status_code == 400 and response.json()["field"] == "name"
    bad = {"farm": "farm-a", "name": "Fast", "kind": "robot_tractor", "max_speed_mps": -1}
    assert (
        world.client(world.owner).post(URL, bad, format="json").json()["field"] == "max_speed_mps"
    )


def test_a_too_high_speed_limit_is_refused_in_the_farmers_units_and_language(world):
    vehicle = f"{URL}{world.robot.id}/"
    client = world.client(world.owner)
    answer = client.patch(vehicle, {"max_speed_mps": 20}, format="json").json()
    assert answer["field"] == "max_speed_mps"
    assert "at most 15 m/s (54 km/h)" in answer["error"]
    norwegian = client.patch(
        vehicle, {"max_speed_mps": 20}, format="json", HTTP_ACCEPT_LANGUAGE="nb"
    ).json()
    assert "høyst 15 m/s (54 km/h)" in norwegian["error"]
    # DRF's own messages come in Norwegian too.
    typed = client.patch(
        vehicle, {"max_speed_mps": "fast"}, format="json", HTTP_ACCEPT_LANGUAGE="nb"
    ).json()
    assert "gyldig tall" in typed["error"], typed
    world.robot.refresh_from_db()
    assert world.robot.max_speed_mps != 20


def test_a_new_key_is_shown_once_and_works(world):
    response = world.client(world.owner).post(f"{URL}{world.robot.id}/keys/")
    assert response.status_code == 201
    secret = response.json()["key"]
    listing = world.client(world.owner).get(f"{URL}{world.robot.id}/keys/").json()
    assert all("key" not in k for k in listing)
    report = world.agent(secret).post(
        "/api/agent/v1/report", {"boot_id": "boot-0001"}, format="json"
    )
    assert report.status_code == 200


def test_operators_cannot_make_keys_and_revoked_keys_stop_working(world):
    assert world.client(world.operator).post(f"{URL}{world.robot.id}/keys/").status_code == 403
    key = VehicleKey.objects.filter(vehicle=world.robot).first()
    revoke = world.client(world.owner).post(f"{URL}{world.robot.id}/keys/{key.id}/revoke/")
    assert revoke.status_code == 200 and revoke.json()["revoked"]
    report = world.agent(world.robot_key).post(
        "/api/agent/v1/report", {"boot_id": "boot-0001"}, format="json"
    )
    assert report.status_code == 401


def test_the_track_returns_a_time_range_thinned_to_max_points(world):
    start = datetime.now(UTC) - timedelta(minutes=10)
    TelemetrySample.objects.bulk_create(
        [
            TelemetrySample(
                vehicle=world.robot,
                boot_id="boot-0001",
                seq=i,
                t=start + timedelta(seconds=i),
                lat=60.87 + i * 1e-5,
                lon=10.61 + (i % 7) * 1e-5,
            )
            for i in range(300)
        ]
    )
    url = f"{URL}{world.robot.id}/track/"
    full = world.client(world.viewer).get(url).json()
    assert len(full) == 300
    window = (
        world.client(world.viewer)
        .get(
            url,
            {
                "start": (start + timedelta(seconds=100)).isoformat(),
                "end": (start + timedelta(seconds=199)).isoformat(),
            },
        )
        .json()
    )
    assert len(window) == 100
    thin = world.client(world.viewer).get(url, {"max_points": 50}).json()
    assert 2 <= len(thin) <= 50
    assert thin[0]["t"] == full[0]["t"] and thin[-1]["t"] == full[-1]["t"]


def test_a_bad_track_time_is_a_400(world):
    response = world.client(world.viewer).get(
        f"{URL}{world.robot.id}/track/", {"start": "last tuesday"}
    )
    assert response.status_code == 400 and "start" in response.json()["error"]
