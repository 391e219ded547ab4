"""A robot agent process drives a waypoint task against a live server process."""

import time
from datetime import UTC, datetime

import pytest

from agents import demo_farm
from agents.geo import distance_m
from tests.integration.conftest import import_route, route_file, start_robot, wait_until

pytestmark = pytest.mark.integration

ROUTE_M = [(30.0, 15.0), (60.0, 15.0), (60.0, 40.0)]


def test_a_robot_completes_a_waypoint_task_and_the_whole_track_is_stored(
    fleet_server, agents, tmp_path
):
    robot = start_robot(fleet_server, agents, tmp_path)
    alsvinn = fleet_server.vehicle_id("Alsvinn")
    wait_until(
        lambda: fleet_server.query(
            "SELECT COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ?", alsvinn
        )[0][0],
        15,
        "the robot's first report",
    )
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(fleet_server, route_file(tmp_path, "lap", route), "lap")
    farmer = fleet_server.farmer()
    task = farmer.command(alsvinn, "follow_waypoints", route_id=route_id)

    final = wait_until(
        lambda: (t := farmer.task(task["id"]))["state"] in ("succeeded", "failed") and t,
        25,
        f"task end; agent log:\n{robot.log_tail()}",
    )
    assert final["state"] == "succeeded", final
    assert final["progress"] == pytest.approx(1.0)

    assert robot.stop() == 0  # Ctrl-C: flushes what is buffered, then exits
    produced, boot_id = robot.stats()["produced"], robot.stats()["boot_id"]
    rows = fleet_server.query(
        "SELECT seq, lat, lon, state FROM vehicles_telemetrysample "
        "WHERE vehicle_id = ? AND boot_id = ? ORDER BY seq",
        alsvinn,
        boot_id,
    )
    seqs = [row[0] for row in rows]
    assert seqs == list(range(produced))  # every sample, once, none missing
    driving = [row for row in rows if row[3] == "following_waypoints"]
    assert len(driving) >= 100  # ~5 Hz over the ~40 s (virtual) lap
    last_lat, last_lon = driving[-1][1], driving[-1][2]
    assert distance_m(last_lat, last_lon, *route[-1]) < 1.5
    # The track passes every waypoint: each one has a stored sample within 1.5 m.
    for lat, lon in route:
        assert min(distance_m(r[1], r[2], lat, lon) for r in driving) < 1.5


def test_a_farmers_stop_is_obeyed_at_once(fleet_server, agents, tmp_path):
    robot = start_robot(fleet_server, agents, tmp_path, speedup=1.0)
    alsvinn = fleet_server.vehicle_id("Alsvinn")
    wait_until(lambda: robot.stats().get("posts_ok"), 15, "the robot's first report")
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(fleet_server, route_file(tmp_path, "lap", route), "lap")
    farmer = fleet_server.farmer()
    farmer.command(alsvinn, "follow_waypoints", route_id=route_id)
    wait_until(
        lambda: fleet_server.query(
            "SELECT COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ? AND speed > 1.0",
            alsvinn,
        )[0][0],
        15,
        "the robot under way",
    )
    asked_at = time.time()
    farmer.command(alsvinn, "stop")
    first = wait_until(
        lambda: fleet_server.query(
            "SELECT t FROM vehicles_telemetrysample WHERE vehicle_id = ? AND state = 'stopped' "
            "ORDER BY seq LIMIT 1",
            alsvinn,
        ),
        5,
        "a stopped sample",
    )
    stop_latency_s = unix(first[0][0]) - asked_at
    assert stop_latency_s < 0.6, stop_latency_s  # the next answer, one loop tick, one sample
    time.sleep(3.0)
    last = fleet_server.query(
        "SELECT state, speed FROM vehicles_telemetrysample "
        "WHERE vehicle_id = ? ORDER BY seq DESC LIMIT 1",
        alsvinn,
    )[0]
    assert last == ("stopped", 0.0) or (last[0] == "stopped" and last[1] < 0.05)
    print(f"stop latency {stop_latency_s:.3f} s")


def unix(text: str) -> float:
    """A stored time (SQLite keeps it as naive UTC text) -> unix seconds."""
    stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
    return (stamp if stamp.tzinfo else stamp.replace(tzinfo=UTC)).timestamp()
