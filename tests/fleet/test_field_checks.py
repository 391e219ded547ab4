"""POST /api/v1/fields/check: before a field's corners are saved, the farmer hears
whether it crosses the fence and which field it overlaps, by how much."""

import pytest

from tests.conftest import FARM_A_LAT, FARM_A_LON, square

URL = "/api/v1/fields/check/"


def check(world, boundary, user=None, **more):
    client = world.client(user or world.operator)
    return client.post(URL, {"farm": "farm-a", "boundary": boundary, **more}, format="json")


def test_a_field_inside_the_fence_and_apart_from_the_others_has_no_warning(world):
    answer = check(world, square(FARM_A_LAT - 0.004, FARM_A_LON))
    assert answer.status_code == 200
    body = answer.json()
    assert body["outside_fence_ha"] == pytest.approx(0.0, abs=1e-6)
    assert body["overlaps"] == []
    assert body["area_ha"] == pytest.approx(2.4, rel=0.05)  # 220 m x 111 m


def test_a_field_across_the_fence_and_over_storaker_is_warned_with_the_areas(world):
    # Half over Storåker (centred 0.003 north), and poking past the fence's east side.
    answer = check(world, square(FARM_A_LAT + 0.003, FARM_A_LON + 0.0095)).json()
    assert answer["outside_fence_ha"] == pytest.approx(answer["area_ha"] / 4, rel=0.05)
    assert answer["overlaps"] == []
    over = check(world, square(FARM_A_LAT + 0.003, FARM_A_LON + 0.001)).json()
    assert [o["name"] for o in over["overlaps"]] == ["Storåker"]
    assert over["overlaps"][0]["area_ha"] == pytest.approx(over["area_ha"] / 2, rel=0.05)


def test_editing_a_field_does_not_warn_of_its_own_old_corners(world):
    answer = check(world, square(FARM_A_LAT + 0.003, FARM_A_LON), field=world.field.id).json()
    assert answer["overlaps"] == []


def test_a_bad_boundary_is_a_400_that_names_it_and_another_farm_is_a_404(world):
    bad = check(world, {"type": "Point", "coordinates": [10, 60]})
    assert bad.status_code == 400 and "boundary" in bad.json()["field"]
    assert check(world, square(FARM_A_LAT, FARM_A_LON), user=world.outsider).status_code == 404
