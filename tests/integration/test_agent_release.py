"""Release after Stop all, with real agent processes: the manned tractor's driver drives
on, the robot stays where it stands (no task, even on a low battery)."""

import pytest

from tests.integration.conftest import start_robot, start_tractor, wait_until

pytestmark = pytest.mark.integration


def latest(server, vehicle_id: int, boot: str) -> tuple:
    return server.query(
        "SELECT state, speed, extras FROM vehicles_telemetrysample "
        "WHERE vehicle_id = ? AND boot_id = ? ORDER BY seq DESC LIMIT 1",
        vehicle_id,
        boot,
    )[0]


def test_stop_all_then_release_the_tractor_drives_on_and_the_robot_stays(
    fleet_server, agents, tmp_path
):
    tractor = start_tractor(fleet_server, agents, tmp_path, (20.0, 40.0), speedup=1.0)
    robot = start_robot(fleet_server, agents, tmp_path, "--battery", "20", speedup=1.0)  # low
    arvaker, alsvinn = fleet_server.vehicle_id("Arvaker"), fleet_server.vehicle_id("Alsvinn")
    boots = {}
    for name, agent in (("Arvaker", tractor), ("Alsvinn", robot)):
        boots[name] = wait_until(
            lambda agent=agent: agent.stats().get("posts_ok") and agent.stats()["boot_id"],
            30,
            f"{name}'s first report",
        )
    wait_until(lambda: latest(fleet_server, arvaker, boots["Arvaker"])[1] > 1.0, 30, "driving")
    farmer = fleet_server.farmer()
    stopped = farmer.post("/api/v1/farms/apelsvoll/stop-all", {}).json()
    assert stopped == {"stopped": 3}
    wait_until(
        lambda: latest(fleet_server, arvaker, boots["Arvaker"])[1] < 0.05, 10, "tractor stopped"
    )
    wait_until(
        lambda: latest(fleet_server, alsvinn, boots["Alsvinn"])[0] == "stopped", 10, "robot stopped"
    )

    released = farmer.post("/api/v1/tasks/", {"vehicle": arvaker, "kind": "release"})
    assert released.status_code == 200 and released.json() == {"released": 1}
    wait_until(lambda: latest(fleet_server, arvaker, boots["Arvaker"])[1] > 1.0, 30, "drives on")
    assert farmer.post("/api/v1/farms/apelsvoll/release-all", {}).json() == {"released": 2}
    wait_until(
        lambda: latest(fleet_server, alsvinn, boots["Alsvinn"])[0] == "idle", 10, "robot idle"
    )
    # Released on 20 % it does not drive off to charge by itself: it says so and waits.
    posts = robot.stats()["posts_ok"]
    wait_until(lambda: robot.stats().get("posts_ok", 0) >= posts + 5, 20, "five more reports")
    state, speed, extras = latest(fleet_server, alsvinn, boots["Alsvinn"])
    assert (state, speed) == ("idle", 0.0), robot.log_tail()
    assert "battery low" in extras, extras
