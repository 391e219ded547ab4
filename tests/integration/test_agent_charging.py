"""A full automatic charging cycle between two agent processes, in accelerated time."""

import pytest

from agents import demo_farm
from agents.fleet import free_udp_port
from tests.integration.conftest import (
    AgentProcess,
    import_route,
    route_file,
    start_robot,
    wait_until,
)

pytestmark = pytest.mark.integration

SPEEDUP = 20.0
# Idle, the battery drains 0.002 %/s: at 20x that is 0.04 % a real second, so 27 %
# leaves 50 real seconds between the robot's start and its task, however busy the
# machine. Driving drains 0.02 %/m, so it crosses 25 % after about 100 m: half-way
# along the route's second leg, while it follows the route (the case under test).
BATTERY_PCT = "27.0"
ROUTE_M = [(35.0, 15.0), (135.0, 15.0), (135.0, 28.0), (55.0, 28.0)]


def collapse(states: list[str]) -> list[str]:
    """A run of equal states as one: the order the states came in."""
    return [s for i, s in enumerate(states) if i == 0 or states[i - 1] != s]


def test_low_battery_drive_to_station_plug_charge_unplug_and_resume(fleet_server, agents, tmp_path):
    # Everything slow comes first (a manage.py process, the farmer's log-in), so the
    # robot's idle time before its task is one report and one command.
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(fleet_server, route_file(tmp_path, "long", route), "long")
    farmer = fleet_server.farmer()
    alsvinn, acs = fleet_server.vehicle_id("Alsvinn"), fleet_server.vehicle_id("ACS")
    station_lat, station_lon = demo_farm.latlon(*demo_farm.CHARGING_STATION_M)
    station_port = free_udp_port()
    charger = AgentProcess(
        tmp_path,
        fleet_server.url,
        fleet_server.keys["ACS"],
        "charger",
        "ACS",
        "--lat",
        str(station_lat),
        "--lon",
        str(station_lon),
        "--speedup",
        str(SPEEDUP),
        "--m2m-port",
        str(station_port),
    )
    agents.append(charger)
    robot = start_robot(
        fleet_server,
        agents,
        tmp_path,
        "--battery",
        BATTERY_PCT,
        "--charge-rate",
        "3.0",
        "--station-lat",
        str(station_lat),
        "--station-lon",
        str(station_lon),
        "--station-m2m",
        f"127.0.0.1:{station_port}",
        speedup=SPEEDUP,
    )
    wait_until(lambda: robot.stats().get("posts_ok"), 30, "the robot's first report")
    task = farmer.command(alsvinn, "follow_waypoints", route_id=route_id)

    final = wait_until(
        lambda: (t := farmer.task(task["id"]))["state"] in ("succeeded", "failed") and t,
        120,  # a guard against hanging, not a speed claim: a loaded machine runs 20x slower
        f"task end; robot log:\n{robot.log_tail()}",
    )
    assert final["state"] == "succeeded", final
    robot.stop()
    charger.stop()

    robot_rows = fleet_server.query(
        "SELECT state, battery, json_extract(extras, '$.reason') FROM vehicles_telemetrysample"
        " WHERE vehicle_id = ? ORDER BY t, seq",
        alsvinn,
    )
    # At 20x a slow answer from a busy machine is 20x longer in the robot's time, so it may
    # hold for its lease now and then; that is the lease working, not the cycle failing.
    holds = {r[2] for r in robot_rows if r[0] == "holding"}
    assert holds <= {"link_lost"}
    states = collapse([r[0] for r in robot_rows if r[0] not in ("idle", "holding")])
    assert states[:1] == ["following_waypoints"], (
        f"the battery ran low before the task began: {states}, first samples {robot_rows[:3]}"
    )
    assert states == [
        "following_waypoints",
        "going_to_charging_station",
        "charging",
        "following_waypoints",
    ]
    charged = [r[1] for r in robot_rows if r[0] == "charging"]
    assert min(charged) < 25.0 and max(charged) >= 89.5
    station_states = collapse(
        [
            r[0]
            for r in fleet_server.query(
                "SELECT state FROM vehicles_telemetrysample WHERE vehicle_id = ? ORDER BY t, seq",
                acs,
            )
        ]
    )
    for state in ("moving_to_robot", "plugging", "plugged", "unplugging", "returning_cable"):
        assert state in station_states
    assert station_states[-1] == "at_wall"
