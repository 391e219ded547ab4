"""/api/v1/tasks/: commands through dispatch, with membership and role checked."""

from tasks.models import State, Task

URL = "/api/v1/tasks/"


def command(world, user, vehicle, kind, **params):
    return world.client(user).post(
        URL, {"vehicle": vehicle.id, "kind": kind, "params": params}, format="json"
    )


def test_an_operator_sends_follow_waypoints(world):
    response = command(
        world, world.operator, world.robot, "follow_waypoints", route_id=world.route.id
    )
    assert response.status_code == 201
    task = Task.objects.get(pk=response.json()["id"])
    assert (task.kind, task.state, task.created_by) == (
        "follow_waypoints",
        State.QUEUED,
        world.operator,
    )


def test_a_viewer_cannot_command(world):
    response = command(
        world, world.viewer, world.robot, "follow_waypoints", route_id=world.route.id
    )
    assert response.status_code == 403
    assert "viewer" in response.json()["error"]
    assert Task.objects.count() == 0
    stop = command(world, world.viewer, world.robot, "stop")
    assert stop.status_code == 403


def test_an_outsider_cannot_see_or_command_farm_a(world):
    response = command(world, world.outsider, world.robot, "stop")
    assert response.status_code == 404
    command(world, world.owner, world.robot, "follow_waypoints", route_id=world.route.id)
    assert world.client(world.outsider).get(URL).json()["results"] == []
    task = Task.objects.get()
    assert world.client(world.outsider).get(f"{URL}{task.id}/").status_code == 404


def test_a_refused_command_answers_400_with_the_reason(world):
    response = command(
        world, world.owner, world.tractor, "follow_waypoints", route_id=world.route.id
    )
    assert response.status_code == 400
    assert response.json()["error"] == "a manned tractor cannot follow waypoints"
    bad = command(
        world,
        world.owner,
        world.robot,
        "follow_leader",
        leader_id=world.tractor.id,
        mode="sideways",
    )
    assert bad.status_code == 400 and bad.json()["field"] == "mode"


def test_an_unknown_kind_is_a_400(world):
    response = command(world, world.owner, world.robot, "fly")
    assert response.status_code == 400


def test_stop_answers_without_a_task(world):
    response = command(world, world.operator, world.robot, "stop")
    assert response.status_code == 200
    world.robot.refresh_from_db()
    assert world.robot.stop_requested


def test_cancel_ends_the_task_with_history(world):
    created = command(
        world, world.operator, world.robot, "follow_waypoints", route_id=world.route.id
    ).json()
    response = world.client(world.operator).post(f"{URL}{created['id']}/cancel/")
    assert response.status_code == 200
    body = response.json()
    assert body["state"] == "cancelled"
    assert [h["to_state"] for h in body["history"]] == ["queued", "cancelled"]
    again = world.client(world.operator).post(f"{URL}{created['id']}/cancel/")
    assert again.status_code == 400


def test_the_list_filters_by_vehicle_and_open(world):
    command(world, world.operator, world.robot, "follow_waypoints", route_id=world.route.id)
    command(world, world.operator, world.charger, "unplug_cable")
    listing = world.client(world.viewer).get(URL, {"vehicle": world.robot.id, "open": 1}).json()
    assert [t["vehicle"] for t in listing["results"]] == [world.robot.id]


def test_stop_all_needs_an_operator_and_stops_the_farm(world):
    url = f"/api/v1/farms/{world.farm_a.slug}/stop-all"
    assert world.client(world.viewer).post(url).status_code == 403
    assert world.client(world.outsider).post(url).status_code == 404
    response = world.client(world.operator).post(url)
    assert response.json() == {"stopped": 3}


def test_anonymous_callers_are_refused(world):
    assert world.client().get(URL).status_code == 403
    assert world.client().post(URL, {}, format="json").status_code == 403
