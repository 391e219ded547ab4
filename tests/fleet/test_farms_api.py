"""/api/v1/farms/, /fields/ and /places/: scoped to members, fields validated."""

from fleet.models import Field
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
