"""A NUL character anywhere in what a farmer sends is a 400 naming the field: PostgreSQL
cannot store one in text or JSON, and finding that out in the database was a 500."""

import pytest

from tests.conftest import square


@pytest.mark.parametrize("method", ["post", "put"])
def test_a_farm_slug_with_a_nul_is_no_such_farm(world, method):
    body = {"farm": "farm\x00a", "name": "Probe", "kind": "robot_tractor"}
    client = world.client(world.owner)
    if method == "post":
        answer = client.post("/api/v1/vehicles/", body, format="json")
    else:
        answer = client.put(f"/api/v1/vehicles/{world.robot.id}/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "farm"


@pytest.mark.parametrize("where", ["key", "value"])
def test_a_boundary_with_a_nul_is_refused_naming_it(world, where):
    boundary = square(60.88, 10.62)
    boundary |= {"note\x00": 1} if where == "key" else {"note": "a\x00b"}
    body = {"farm": "farm-a", "name": "Probe", "boundary": boundary}
    answer = world.client(world.owner).post("/api/v1/fields/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "boundary"


def test_command_params_with_a_nul_are_refused_naming_them(world):
    body = {
        "vehicle": world.robot.id,
        "kind": "follow_waypoints",
        "params": {"route_id": world.route.id, "note": "x\x00"},
    }
    answer = world.client(world.operator).post("/api/v1/tasks/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "params"


def test_command_params_with_a_number_past_64_bits_are_refused_naming_them(world):
    """Found by the schemathesis run: the NUL check's encoder raised on 2**64 (a 500)."""
    body = {
        "vehicle": world.robot.id,
        "kind": "follow_waypoints",
        "params": {"route_id": world.route.id, "note": 2**64},
    }
    answer = world.client(world.operator).post("/api/v1/tasks/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "params"


def test_a_name_with_a_nul_is_refused_naming_it(world):
    body = {"farm": "farm-a", "name": "Pro\x00be", "kind": "robot_tractor"}
    answer = world.client(world.owner).post("/api/v1/vehicles/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "name"
