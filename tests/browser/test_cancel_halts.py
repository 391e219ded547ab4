"""Cancel in the Tasks panel halts a real robot agent (a process, over real sockets).

The robot is the simulated Alsvinn running `python -m agents run` against the
browser suite's server in real time. Its reported speed (the samples it stores,
not the map's picture) must fall to 0 within 2 s of the farmer's tap and stay 0
for 10 s; a queued task cancelled before it starts must never start.

"0" is the speed a farmer reads (the menu shows one decimal): under 0.05 m/s.
The route is driven at 0.8 m/s, slow work: the simulated drive brakes no harder
than it accelerates (0.8 m/s² and a 0.25 s lag), so braking alone takes 1.1 s
from 0.8 m/s and 2.4 s from the robot's full 1.8 m/s, whatever the software
does. The software's part (tap to the robot's halted sample) is printed too.
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import ROUTE
from tests.browser.test_menus import open_menu
from tests.integration.conftest import AgentProcess, wait_until

pytestmark = pytest.mark.browser

STILL_MPS = 0.05
HALT_WITHIN_S = 2.0
STAYS_S = 10.0
TEST_ROUTE = "Slow lap"
MAKE_ROUTE = """
import json, sys
from fleet.models import Farm
from tasks.models import Route
points = json.loads(sys.argv[-1])
Route.objects.get_or_create(farm=Farm.objects.get(slug="apelsvoll"), name="Slow lap",
    defaults={"points": points, "speeds": [0.8] * len(points), "length_m": 400.0})
"""


@pytest.fixture
def robot(live, tmp_path):
    """Alsvinn as a real agent on the route's start, heading along its first leg (east)."""
    live.reset()
    live.server.manage("shell", "-c", MAKE_ROUTE.replace("sys.argv[-1]", repr(json.dumps(ROUTE))))
    lat, lon = ROUTE[0]
    agent = AgentProcess(
        tmp_path,
        live.url,
        live.keys["Alsvinn"],
        "robot",
        "Alsvinn",
        *("--lat", str(lat), "--lon", str(lon), "--heading", "90", "--speedup", "1"),
    )
    try:
        boot = wait_until(
            lambda: agent.stats().get("posts_ok") and agent.stats()["boot_id"],
            30,
            "the robot's first report",
        )
        agent.boot = boot
        yield agent
    finally:
        agent.stop()
        live.reset()


def samples(live, boot: str, since: float = 0.0) -> list[tuple[float, float, str]]:
    rows = live.server.query(
        "SELECT t, speed, state FROM vehicles_telemetrysample WHERE boot_id = ? ORDER BY seq", boot
    )
    return [(unix(t), speed or 0.0, state) for t, speed, state in rows if unix(t) >= since]


def unix(text: str) -> float:
    stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
    return (stamp if stamp.tzinfo else stamp.replace(tzinfo=UTC)).timestamp()


def route_id(live, name: str) -> int:
    routes = live.api().get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
    return next(r["id"] for r in routes if r["name"] == name)


def under_way(live, robot) -> None:
    """The robot drives its route at the route's speed (the last five samples)."""

    def steady() -> bool:
        last = samples(live, robot.boot, time.time() - 3)[-5:]
        return len(last) == 5 and all(0.7 < speed < 0.9 for _, speed, _ in last)

    wait_until(steady, 30, f"the robot under way; agent log:\n{robot.log_tail()}")


def halts_and_stays_still(live, robot, asked_at: float) -> float:
    """Seconds from the tap to the first still sample; then 10 s of still samples."""
    still = wait_until(
        lambda: next(
            (t for t, speed, _ in samples(live, robot.boot, asked_at) if speed < STILL_MPS), None
        ),
        15,
        "a still sample",
        every_s=0.05,
    )
    halted = next(t for t, _, state in samples(live, robot.boot, asked_at) if state == "idle")
    print(f"tap to halt (the robot's first idle sample): {halted - asked_at:.2f} s")
    wait_until(lambda: samples(live, robot.boot, still + STAYS_S), 30, "10 s of samples")
    later = samples(live, robot.boot, still)
    window = [s for s in later if s[0] <= still + STAYS_S]
    assert len(window) >= 9, window  # at least the idle rate, 1 Hz
    assert max(speed for _, speed, _ in window) < STILL_MPS, window
    assert window[-1][2] == "idle"
    return still - asked_at


def send_follow_waypoints(page, live, name: str) -> None:
    sheet = open_menu(page, "Alsvinn")
    sheet.get_by_role("button", name="Follow waypoints").click()
    sheet.get_by_label("Route").select_option(str(route_id(live, name)))
    sheet.get_by_role("button", name="Follow waypoints…").click()
    sheet.get_by_role("button", name="Confirm").click()
    expect(sheet.get_by_role("status")).to_contain_text("Sent")
    sheet.get_by_role("button", name="Close").click()


def test_cancel_in_the_tasks_panel_halts_the_robot_within_2_s(open_page, live, robot):
    page = open_page()
    send_follow_waypoints(page, live, TEST_ROUTE)
    under_way(live, robot)
    page.get_by_role("button", name="Tasks").click()
    card = page.locator("#tasks-panel .task[data-state=running]")
    expect(card).to_have_count(1, timeout=5000)
    task_id = int(card.get_attribute("data-task"))
    asked_at = time.time()
    card.get_by_role("button", name="Cancel").click()
    expect(page.locator(f'#tasks-panel .task[data-task="{task_id}"]')).to_have_attribute(
        "data-state", "cancelled"
    )
    took_s = halts_and_stays_still(live, robot, asked_at)
    print(f"cancel to standstill: {took_s:.2f} s")
    assert took_s < HALT_WITHIN_S, took_s
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_have_attribute("data-status", "idle")
    # The task's last status reached the server: where the robot halted.
    task = live.api().get(f"/api/v1/tasks/{task_id}/").json()
    assert task["state"] == "cancelled" and task["message"].startswith("halted at "), task
    assert task["progress"] > 0.0


def test_a_queued_task_cancelled_before_it_starts_never_starts(open_page, live, robot):
    farmer = live.api()
    alsvinn = live.vehicle("Alsvinn")["id"]
    page = open_page()
    send_follow_waypoints(page, live, TEST_ROUTE)
    under_way(live, robot)
    queued = farmer.post(
        "/api/v1/tasks/",
        json={
            "vehicle": alsvinn,
            "kind": "follow_waypoints",
            "queue": True,
            "params": {"route_id": route_id(live, "Row 1")},
        },
    ).json()
    page.get_by_role("button", name="Tasks").click()
    waiting = page.locator(f'#tasks-panel .task[data-task="{queued["id"]}"]')
    expect(waiting).to_contain_text("Queued")
    waiting.get_by_role("button", name="Cancel").click()
    expect(waiting).to_have_attribute("data-state", "cancelled")
    running = page.locator("#tasks-panel .task[data-state=running]")
    asked_at = time.time()
    running.get_by_role("button", name="Cancel").click()
    took_s = halts_and_stays_still(live, robot, asked_at)
    print(f"cancel to standstill with a cancelled task queued: {took_s:.2f} s")
    assert took_s < HALT_WITHIN_S, took_s
    history = farmer.get(f"/api/v1/tasks/{queued['id']}/").json()["history"]
    assert [h["to_state"] for h in history] == ["queued", "cancelled"], "it was never sent"
    states = {state for _, _, state in samples(live, robot.boot, asked_at)}
    assert states <= {"following_waypoints", "idle"}, states
