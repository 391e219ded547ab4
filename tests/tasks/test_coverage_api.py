import pytest

from tasks.models import Route


def coverage(world, user, **body):
    return world.client(user).post(f"/api/v1/fields/{world.field.id}/coverage", body, format="json")


def test_an_operator_plans_a_12_m_coverage_route_for_follow_waypoints(world):
    answer = coverage(world, world.operator, working_width_m=12, min_turn_radius_m=5, headland_m=12)

    assert answer.status_code == 201
    body = answer.json()
    assert body["coverage_pct"] >= 97.0
    route = Route.objects.get(pk=body["route"]["id"])
    assert (route.purpose, route.field, route.source_format) == ("work", world.field, "coverage")
    assert route.length_m == pytest.approx(body["length_m"])
    assert len(route.points) == len(body["points"]) > 10


def test_a_preview_plan_saves_no_route(world):
    before = Route.objects.count()

    answer = coverage(world, world.owner, working_width_m=12, angle_deg=90, preview=True)

    assert answer.status_code == 200
    assert answer.json()["route"] is None and answer.json()["angle_deg"] == 90
    assert Route.objects.count() == before


def test_a_leader_with_a_follower_plans_24_m_passes(world):
    answer = coverage(world, world.owner, working_width_m=12, followers=1, preview=True)

    assert answer.json()["formation_width_m"] == 24


def test_a_missing_width_is_a_400_naming_it(world):
    answer = coverage(world, world.owner, headland_m=12)

    assert answer.status_code == 400
    assert answer.json()["where"] == "working_width_m"


def test_a_headland_that_leaves_nothing_is_a_400(world):
    answer = coverage(world, world.owner, working_width_m=12, headland_m=150)

    assert answer.status_code == 400
    assert "leaves nothing" in answer.json()["error"]


def test_a_viewer_may_not_plan_and_farm_b_cannot_see_the_field(world):
    assert coverage(world, world.viewer, working_width_m=12).status_code == 403
    assert coverage(world, world.outsider, working_width_m=12).status_code == 404
