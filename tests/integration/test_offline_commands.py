"""A command for an offline robot: real agent processes and a real server over sockets.

The robot goes offline the way a frozen vehicle computer does (SIGSTOP: no
reports, its sockets open) and comes back with SIGCONT. Without `when_offline`
the command is refused; with "wait" a robot back within OFFLINE_COMMAND_WAIT
starts it, and one back after it starts nothing.
"""

import os
import shutil
import signal
import time
from datetime import UTC, datetime

import pytest

from agents import demo_farm
from tests.integration.conftest import (
    FleetServer,
    import_route,
    route_file,
    start_robot,
    wait_until,
)

pytestmark = pytest.mark.integration

WAIT_S = 6.0
OFFLINE_AFTER_S = 1.0
ROUTE_M = [(30.0, 15.0), (60.0, 15.0), (60.0, 40.0)]


@pytest.fixture
def server(seeded_template, tmp_path, monkeypatch):
    template, keys = seeded_template
    monkeypatch.setenv("OFFLINE_COMMAND_WAIT", str(WAIT_S))
    monkeypatch.setenv("OFFLINE_AFTER", str(OFFLINE_AFTER_S))
    db_path = tmp_path / "db.sqlite3"
    shutil.copy(template, db_path)
    server = FleetServer(db_path=db_path, keys=keys, workdir=tmp_path)
    server.start()
    yield server
    server.stop()


def follow(farmer, robot_id: int, route_id: int, **extra):
    body = {"vehicle": robot_id, "kind": "follow_waypoints", "params": {"route_id": route_id}}
    return farmer.post("/api/v1/tasks/", {**body, **extra})


def freeze(robot) -> None:
    os.kill(robot.process.pid, signal.SIGSTOP)


def thaw(robot) -> None:
    os.kill(robot.process.pid, signal.SIGCONT)


def silent(server, vehicle_id: int) -> bool:
    """The server has not heard the robot for longer than OFFLINE_AFTER."""
    (last_seen,) = server.query("SELECT last_seen FROM vehicles_vehicle WHERE id = ?", vehicle_id)[
        0
    ]
    heard = datetime.fromisoformat(last_seen).replace(tzinfo=UTC).timestamp()
    return time.time() - heard > OFFLINE_AFTER_S + 0.5


def refused_as_offline(farmer, robot_id: int, route_id: int) -> bool:
    answer = follow(farmer, robot_id, route_id)
    return answer.status_code == 400 and answer.json().get("field") == "when_offline"


def samples_since(server, vehicle_id: int, since: str) -> list[tuple]:
    return server.query(
        "SELECT t, state FROM vehicles_telemetrysample WHERE vehicle_id = ? AND t > ? ORDER BY seq",
        vehicle_id,
        since,
    )


def db_now() -> str:
    """Now as the server stores sample times (naive UTC text), to compare in SQL."""
    return datetime.now(UTC).replace(tzinfo=None).isoformat(sep=" ")


def test_refused_without_when_offline_and_started_if_it_comes_back_in_time(
    server, agents, tmp_path
):
    robot = start_robot(server, agents, tmp_path, speedup=1.0)
    alsvinn = server.vehicle_id("Alsvinn")
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(server, route_file(tmp_path, "lap", route), "lap")
    farmer = server.farmer()
    wait_until(lambda: robot.stats().get("posts_ok"), 30, "the robot's first report")
    freeze(robot)
    try:
        wait_until(lambda: silent(server, alsvinn), 15, "Alsvinn silent")
        assert refused_as_offline(farmer, alsvinn, route_id)
        assert server.query("SELECT COUNT(*) FROM tasks_task")[0][0] == 0, "nothing was sent"
        waiting = follow(farmer, alsvinn, route_id, when_offline="wait")
        assert waiting.status_code == 201, waiting.text
        task = waiting.json()
    finally:
        thaw(robot)
    started = wait_until(
        lambda: (t := farmer.task(task["id"]))["state"] == "running" and t,
        WAIT_S,
        f"the task started; agent log:\n{robot.log_tail()}",
    )
    assert started["started_at"] < started["expires_at"]
    wait_until(
        lambda: server.query(
            "SELECT COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ? "
            "AND state = 'following_waypoints' AND speed > 0.5",
            alsvinn,
        )[0][0],
        15,
        "the robot driving",
    )


def test_a_robot_back_after_the_wait_starts_nothing(server, agents, tmp_path):
    robot = start_robot(server, agents, tmp_path, speedup=1.0)
    alsvinn = server.vehicle_id("Alsvinn")
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(server, route_file(tmp_path, "lap", route), "lap")
    farmer = server.farmer()
    wait_until(lambda: robot.stats().get("posts_ok"), 30, "the robot's first report")
    freeze(robot)
    try:
        wait_until(lambda: silent(server, alsvinn), 15, "Alsvinn silent")
        assert refused_as_offline(farmer, alsvinn, route_id)
        task = follow(farmer, alsvinn, route_id, when_offline="wait").json()
        gives_up = datetime.fromisoformat(task["expires_at"].replace("Z", "+00:00")).timestamp()
        # Waiting for the clock itself: the command's time must run out while it is away.
        wait_until(lambda: time.time() > gives_up + 0.5, WAIT_S + 5, "the wait to run out")
        back_at = db_now()
    finally:
        thaw(robot)
    wait_until(lambda: len(samples_since(server, alsvinn, back_at)) >= 3, 20, "reports again")
    final = farmer.task(task["id"])
    assert final["state"] == "expired", final
    assert [h["to_state"] for h in final["history"]] == ["queued", "expired"]
    states = {state for _, state in samples_since(server, alsvinn, back_at)}
    assert states == {"idle"}, states
