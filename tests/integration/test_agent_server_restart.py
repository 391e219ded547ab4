"""Killing and restarting the server mid-mission loses no sample and stores none twice."""

import json

import pytest

from agents import demo_farm
from tests.integration.conftest import (
    import_route,
    route_file,
    start_robot,
    wait_until,
)

pytestmark = pytest.mark.integration

ROUTE_M = [(40.0, 15.0), (70.0, 15.0), (70.0, 35.0)]


def stored(server, vehicle_id: int, boot_id: str) -> list[tuple]:
    return server.query(
        "SELECT seq, state, extras FROM vehicles_telemetrysample "
        "WHERE vehicle_id = ? AND boot_id = ? ORDER BY seq",
        vehicle_id,
        boot_id,
    )


def test_a_server_killed_mid_mission_loses_no_sample(fleet_server, agents, tmp_path):
    robot = start_robot(fleet_server, agents, tmp_path)
    alsvinn = fleet_server.vehicle_id("Alsvinn")
    boot_id = wait_until(lambda: robot.stats().get("boot_id"), 15, "the agent's stats")
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(fleet_server, route_file(tmp_path, "square", route), "square")
    farmer = fleet_server.farmer()
    task = farmer.command(alsvinn, "follow_waypoints", route_id=route_id)
    wait_until(
        lambda: (
            sum(r[1] == "following_waypoints" for r in stored(fleet_server, alsvinn, boot_id)) >= 5
        ),
        20,
        "driving",
    )

    fleet_server.kill()  # mid-mission, without warning
    # Away for longer than the 10 s lease: the robot holds, and keeps its samples.
    wait_until(
        lambda: (s := robot.stats()).get("state") == "holding" and s["buffered"] > 0,
        30,
        f"the robot holding with samples kept; agent log:\n{robot.log_tail()}",
    )
    buffered = robot.stats()["buffered"]
    assert robot.alive()
    fleet_server.start()  # same port, same database

    final = wait_until(
        lambda: (
            (t := farmer_task(fleet_server, task["id"]))["state"] in ("succeeded", "failed") and t
        ),
        25,
        f"task end; agent log:\n{robot.log_tail()}",
    )
    assert final["state"] == "succeeded", final
    assert robot.stop() == 0
    stats = robot.stats()
    rows = stored(fleet_server, alsvinn, boot_id)
    assert [row[0] for row in rows] == list(range(stats["produced"]))  # none lost, none twice
    assert stats["posts_failed"] > 0 and stats["buffered"] == 0
    held = [json.loads(row[2]) for row in rows if row[1] == "holding"]
    assert held and all(extras["reason"] == "link_lost" for extras in held)
    print(
        f"produced {stats['produced']}, stored {len(rows)}, buffered while away {buffered}, "
        f"failed posts {stats['posts_failed']}, samples while holding {len(held)}"
    )


def farmer_task(server, task_id: int) -> dict:
    # A fresh client each time: its connection may have died with the old server process.
    farmer = server.farmer()
    try:
        return farmer.task(task_id)
    finally:
        farmer.close()
