"""What a vehicle says of a task the farmer has already ended: where it halted is kept."""

from tasks.models import State, Task
from tests.tasks.test_offline_commands import follow, report
from tests.vehicles.test_report import post, sample

URL = "/api/v1/tasks/"


def test_a_cancelled_task_keeps_where_the_vehicle_halted(world):
    task_id = follow(world).json()["id"]
    directive = report(world, 1)["directive"]
    world.client(world.operator).post(f"{URL}{task_id}/cancel/")
    halted = {
        "task_id": task_id,
        "revision": directive["revision"],
        "status": "failed",
        "progress": 0.42,
        "message": "halted at 42 % (withdrawn by the server)",
    }
    body = {"boot_id": "boot-0001", "samples": [sample(2)], "task_status": [halted]}
    assert post(world, world.robot_key, body).status_code == 200
    task = Task.objects.get(pk=task_id)
    assert task.state == State.CANCELLED  # the farmer's word stands
    assert task.progress == 0.42 and task.message.startswith("halted at 42 %")
