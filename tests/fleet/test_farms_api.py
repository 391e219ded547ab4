"""/api/v1/farms/, /fields/ and /places/: scoped to members, fields validated."""

import pytest
from django.db import IntegrityError

from fleet.api_base import checked_field
from fleet.models import Field, Place
from tests.conftest import square


def test_a_member_sees_only_their_farms_with_their_role(world):
    farms = world.client(world.viewer).get("/api/v1/farms/").json()["results"]
    assert [(f["slug"], f["role"]) for f in farms] == [("farm-a", "viewer")]
    assert farms[0]["utm_zone"] == 32
    assert world.client(world.outsider).get("/api/v1/farms/farm-a/").status_code == 404


def test_an_operator_draws_a_field_and_its_area_is_computed(world):
    body = {
        "farm": "farm-a",
        "name": "New field",
        "boundary": square(60.88, 10.62, 0.0005),
        "entry_lat": 60.88,
        "entry_lon": 10.6195,
        "headland_m": 10,
    }
    response = world.client(world.operator).post("/api/v1/fields/", body, format="json")
    assert response.status_code == 201
    area = response.json()["area_ha"]
    assert 0.5 < area < 0.7  # about 111 m x 54 m


def test_a_self_crossing_boundary_is_refused_with_the_reason(world):
    bowtie = {
        "type": "Polygon",
        "coordinates": [
            [[10.60, 60.87], [10.61, 60.88], [10.61, 60.87], [10.60, 60.88], [10.60, 60.87]]
        ],
    }
    body = {"farm": "farm-a", "name": "Bow tie", "boundary": bowtie}
    response = world.client(world.operator).post("/api/v1/fields/", body, format="json")
    assert response.status_code == 400
    assert response.json()["field"] == "boundary"
    assert "Self-intersection" in response.json()["error"]
    assert not Field.objects.filter(name="Bow tie").exists()


def test_a_viewer_cannot_draw_and_an_outsider_cannot_add_to_farm_a(world):
    body = {"farm": "farm-a", "name": "X", "boundary": square(60.88, 10.62)}
    assert (
        world.client(world.viewer).post("/api/v1/fields/", body, format="json").status_code == 403
    )
    assert (
        world.client(world.outsider).post("/api/v1/fields/", body, format="json").status_code == 400
    )
    assert world.client(world.outsider).get(f"/api/v1/fields/{world.field.id}/").status_code == 404


def test_a_half_given_entry_point_is_refused(world):
    body = {"farm": "farm-a", "name": "Half", "boundary": square(60.88, 10.62), "entry_lat": 60.88}
    response = world.client(world.operator).post("/api/v1/fields/", body, format="json")
    assert response.status_code == 400 and response.json()["field"] == "entry_lat"


def test_only_owners_add_places(world):
    body = {"farm": "farm-a", "name": "Shed", "kind": "parking", "lat": 60.87, "lon": 10.61}
    assert (
        world.client(world.operator).post("/api/v1/places/", body, format="json").status_code == 403
    )
    assert world.client(world.owner).post("/api/v1/places/", body, format="json").status_code == 201


def new_thing(listing: str, farm: str) -> dict:
    return {
        "fields": {"farm": farm, "name": "Probe", "boundary": square(60.88, 10.62)},
        "places": {"farm": farm, "name": "Probe", "kind": "parking", "lat": 60.87, "lon": 10.61},
        "vehicles": {"farm": farm, "name": "Probe", "kind": "robot_tractor"},
    }[listing]


@pytest.mark.parametrize("listing", ["fields", "places", "vehicles"])
def test_an_outsider_cannot_tell_a_farm_that_exists_from_one_that_does_not(world, listing):
    client = world.client(world.outsider)
    theirs = client.post(f"/api/v1/{listing}/", new_thing(listing, "farm-a"), format="json")
    nowhere = client.post(f"/api/v1/{listing}/", new_thing(listing, "no-such"), format="json")
    assert theirs.status_code == nowhere.status_code == 400
    assert theirs.json() == nowhere.json()
    assert theirs.json()["field"] == "farm"


@pytest.mark.parametrize("method", ["post", "patch"])
def test_a_value_the_database_refuses_is_a_400_naming_its_field(world, method):
    client = world.client(world.owner)
    if method == "post":
        body = new_thing("fields", "farm-a") | {"headland_m": -5}
        answer = client.post("/api/v1/fields/", body, format="json")
    else:
        answer = client.patch(
            f"/api/v1/fields/{world.field.id}/", {"headland_m": -5}, format="json"
        )
    assert answer.status_code == 400
    assert answer.json()["field"] == "headland_m"
    assert "name" not in answer.json()["error"]


@pytest.mark.parametrize("radius", [0, -3])
def test_a_place_needs_a_radius_above_zero(world, radius):
    body = new_thing("places", "farm-a") | {"radius_m": radius}
    answer = world.client(world.owner).post("/api/v1/places/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "radius_m"


def test_a_duplicate_name_is_still_named_as_one(world):
    body = new_thing("fields", "farm-a") | {"name": world.field.name}
    answer = world.client(world.owner).post("/api/v1/fields/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "name"
    assert "already has one" in answer.json()["error"]


@pytest.mark.parametrize(
    "model, error, field",
    [
        (Field, "CHECK constraint failed: field_headland_positive", "headland_m"),
        (Place, 'violates check constraint "place_in_range"', "lat"),
        (Place, 'violates check constraint "place_radius_positive"', "radius_m"),
        (Field, "UNIQUE constraint failed: fleet_field.farm_id, fleet_field.name", None),
    ],
)
def test_a_check_the_database_names_is_traced_to_its_field(model, error, field):
    assert checked_field(model, IntegrityError(error)) == field
