"""tasks.services.dispatch: the only way tasks are made and change state."""

import pytest

from tasks import services
from tasks.models import BadTransition, State, Task
from vehicles.models import Event


def test_a_manned_tractor_refuses_follow_waypoints(world):
    with pytest.raises(services.Refused) as refused:
        services.dispatch(
            vehicle=world.tractor, kind="follow_waypoints", params={"route_id": world.route.id}
        )
    assert "manned tractor cannot follow waypoints" in refused.value.message
    assert Task.objects.count() == 0


def test_a_charging_station_cannot_go_to_a_field(world):
    with pytest.raises(services.Refused):
        services.dispatch(
            vehicle=world.charger, kind="go_to_field", params={"field_id": world.field.id}
        )


def test_a_route_of_another_farm_is_refused(world):
    with pytest.raises(services.Refused) as refused:
        services.dispatch(
            vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route_b.id}
        )
    assert refused.value.field == "route_id"


def test_the_leader_must_be_a_tractor_of_the_same_farm(world):
    with pytest.raises(services.Refused) as refused:
        services.dispatch(
            vehicle=world.robot, kind="follow_leader", params={"leader_id": world.robot_b.id}
        )
    assert refused.value.field == "leader_id"
    with pytest.raises(services.Refused):
        services.dispatch(
            vehicle=world.robot, kind="follow_leader", params={"leader_id": world.charger.id}
        )


@pytest.mark.parametrize(
    "params, field",
    [
        ({"mode": "ahead"}, "mode"),
        ({"lambda_m": 0.5}, "lambda_m"),
        ({"lambda_m": "far"}, "lambda_m"),
        ({"controller": "magic"}, "controller"),
    ],
)
def test_follow_leader_parameters_are_checked(world, params, field):
    with pytest.raises(services.Refused) as refused:
        services.dispatch(
            vehicle=world.robot,
            kind="follow_leader",
            params={"leader_id": world.tractor.id} | params,
        )
    assert refused.value.field == field


def test_follow_leader_carries_the_leaders_endpoint(world):
    world.tractor.m2m_host, world.tractor.m2m_port = "10.0.0.7", 47001
    world.tractor.save()
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_leader",
        params={"leader_id": world.tractor.id, "mode": "right", "lambda_m": 7},
    )
    assert task.params["leader_m2m"] == {"host": "10.0.0.7", "port": 47001}
    assert task.params["mode"] == "right" and task.params["lambda_m"] == 7.0


def test_a_new_command_supersedes_the_running_task_and_bumps_the_revision(world):
    first = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    second = services.dispatch(
        vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id}
    )
    first.refresh_from_db()
    assert first.state == State.SUPERSEDED
    assert second.revision == first.revision + 1
    assert [e.to_state for e in first.history.all()] == [State.QUEUED, State.SUPERSEDED]


def test_a_queued_command_waits_for_the_current_one(world):
    first = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    second = services.dispatch(
        vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id}, queue=True
    )
    assert services.current_directive(world.robot)["task_id"] == first.id
    services.apply_task_status(
        world.robot,
        [
            {
                "task_id": first.id,
                "revision": first.revision,
                "status": "succeeded",
                "progress": 1.0,
                "message": "",
            }
        ],
    )
    assert services.current_directive(world.robot)["task_id"] == second.id


def test_go_to_field_builds_a_route_to_the_field_entry(world):
    task = services.dispatch(
        vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id}
    )
    assert task.params["waypoints"][-1] == [world.field.entry_lat, world.field.entry_lon]
    assert task.params["waypoints"][0] == [world.robot.lat, world.robot.lon]


def test_go_to_charging_station_leaves_the_field_by_its_exit_first(world):
    world.robot.lat, world.robot.lon = world.field.centre()
    world.robot.save()
    task = services.dispatch(vehicle=world.robot, kind="go_to_charging_station", params={})
    points = task.params["waypoints"]
    assert points[1] == [world.field.exit_lat, world.field.exit_lon]
    assert points[-1] == [world.charger.lat, world.charger.lon]
    assert task.params["station_id"] == world.charger.id


def test_stop_cancels_open_tasks_records_an_event_and_holds(world):
    task = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    services.dispatch(vehicle=world.robot, kind="stop", by=world.operator)
    task.refresh_from_db()
    world.robot.refresh_from_db()
    assert task.state == State.CANCELLED
    assert world.robot.stop_requested
    assert Event.objects.filter(vehicle=world.robot, kind="stop").count() == 1
    services.dispatch(vehicle=world.robot, kind="go_to_field", params={"field_id": world.field.id})
    world.robot.refresh_from_db()
    assert not world.robot.stop_requested  # another command lifts the Stop


def test_stop_all_covers_every_vehicle_of_the_farm_only(world):
    assert services.stop_all(farm=world.farm_a) == 3
    world.robot_b.refresh_from_db()
    assert not world.robot_b.stop_requested
    for vehicle in (world.robot, world.tractor, world.charger):
        vehicle.refresh_from_db()
        assert vehicle.stop_requested


def test_a_finished_task_cannot_be_cancelled(world):
    task = services.dispatch(vehicle=world.charger, kind="unplug_cable")
    services.cancel(task=task)
    with pytest.raises(services.Refused):
        services.cancel(task=task)


def test_a_task_refuses_a_transition_the_machine_forbids(world):
    task = services.dispatch(
        vehicle=world.charger, kind="plug_cable", params={"robot_id": world.robot.id}
    )
    services.cancel(task=task)
    with pytest.raises(BadTransition):
        task.advance(State.RUNNING)
