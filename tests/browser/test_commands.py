"""Commands from the map: confirmation for motion, one tap for Stop, live progress,
Stop all, the server's reason for a refusal, and a viewer who cannot send."""

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import YARD
from tests.browser.test_menus import ROBOT_MENU, open_menu
from tests.waiting import wait_until

pytestmark = pytest.mark.browser


def open_tasks(live, vehicle_name: str) -> list[dict]:
    vehicle = live.vehicle(vehicle_name)
    answer = live.api().get("/api/v1/tasks/", params={"vehicle": vehicle["id"], "open": 1})
    return answer.json()["results"]


def test_follow_waypoints_shows_the_route_asks_and_its_progress_updates_live(open_page, live):
    live.reset()
    page = open_page()
    sheet = open_menu(page, "Alsvinn")
    sheet.get_by_role("button", name="Follow waypoints").click()
    routes = live.api().get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
    sheet.get_by_label("Route").select_option(
        str(next(r["id"] for r in routes if r["name"] == "Row 1"))
    )
    expect(page.locator("path.route-preview")).to_have_count(1)
    sheet.get_by_role("button", name="Follow waypoints…").click()
    expect(sheet.locator(".confirm")).to_contain_text("Row 1")
    assert open_tasks(live, "Alsvinn") == [], "nothing is sent before the farmer confirms"
    sheet.get_by_role("button", name="Confirm").click()
    expect(sheet.get_by_role("status")).to_contain_text("Sent")

    page.get_by_role("button", name="Tasks").click()
    task = page.locator("#tasks-panel .task").first
    expect(task).to_contain_text("Follow waypoints · Row 1")
    robot = live.agents["Alsvinn"]
    directive = robot.report(YARD[0], YARD[1] + 0.001)["directive"]
    assert directive["kind"] == "follow_waypoints"
    status = {"task_id": directive["task_id"], "revision": directive["revision"], "message": ""}
    robot.report(
        YARD[0],
        YARD[1] + 0.0012,
        speed=1.5,
        state="following_waypoints",
        task_status=[{**status, "status": "running", "progress": 0.4}],
    )
    expect(task).to_have_attribute("data-state", "running", timeout=1000)
    expect(task.locator(".percent")).to_have_text("40 %")
    robot.report(
        YARD[0],
        YARD[1] + 0.0014,
        speed=1.5,
        state="following_waypoints",
        task_status=[{**status, "status": "running", "progress": 0.75}],
    )
    expect(task.locator(".percent")).to_have_text("75 %", timeout=1000)
    robot.report(
        YARD[0],
        YARD[1] + 0.0016,
        state="idle",
        task_status=[{**status, "status": "succeeded", "progress": 1.0}],
    )
    done = page.locator(f'#tasks-panel .task[data-task="{directive["task_id"]}"]')
    expect(done).to_have_attribute("data-state", "succeeded", timeout=1000)


def test_stop_is_one_tap_with_no_question(open_page, live):
    live.reset()
    sheet = open_menu(open_page(), "Alsvinn")
    sheet.get_by_role("button", name="Stop", exact=True).click()
    expect(sheet.get_by_role("status")).to_contain_text("told to stop")
    expect(sheet.locator(".confirm")).to_have_count(0)
    assert live.agents["Alsvinn"].report(YARD[0], YARD[1])["stop"] is True


def test_stop_all_stops_every_vehicle_of_the_farm_and_no_other(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    # Each vehicle's Stop event takes the toast next, and on a busy machine it can
    # do so before a look at it: what the toast said is kept as it changes.
    page.evaluate(
        """() => { const toast = document.querySelector("#toast"); window.said = [];
        new MutationObserver(() => said.push(toast.textContent))
            .observe(toast, {childList: true, characterData: true, subtree: true}); }"""
    )
    page.get_by_role("button", name="Stop all").click()
    page.wait_for_function("window.said.some(text => text.includes('3 vehicles'))")
    for name in ("Alsvinn", "Arvaker", "ACS"):
        assert live.agents[name].report(YARD[0], YARD[1] + 0.0002)["stop"] is True, name
        expect(page.locator(f'.vehicle[data-name="{name}"]')).to_have_attribute(
            "data-status", "holding"
        )
    assert live.agents["Robbie"].report(YARD[0], YARD[1])["stop"] is False


def test_a_refused_command_shows_the_servers_reason(open_page, live):
    live.reset()
    sheet = open_menu(open_page(), "Alsvinn")
    sheet.get_by_role("button", name="Follow leader").click()
    sheet.get_by_label("Leader").select_option(label="Arvaker")
    sheet.get_by_label("Distance (m)").fill("60")
    sheet.get_by_role("button", name="Follow leader…").click()
    sheet.get_by_role("button", name="Confirm").click()
    expect(sheet.get_by_role("alert")).to_contain_text("lambda_m must be between 2 and 50")
    assert open_tasks(live, "Alsvinn") == []


def test_a_viewer_sees_the_menus_but_cannot_send(open_page, live):
    live.reset()
    page = open_page("viewer")
    sheet = open_menu(page, "Alsvinn")
    buttons = sheet.locator(".menu button")
    expect(buttons).to_have_count(len(ROBOT_MENU))
    for index in range(len(ROBOT_MENU)):
        expect(buttons.nth(index)).to_be_disabled()
    expect(sheet).to_contain_text("you can see the commands but not send them")
    expect(page.get_by_role("button", name="Stop all")).to_be_disabled()
    expect(page.get_by_role("button", name="Draw field")).to_have_count(0)
    # And the server says no too, whatever the page shows.
    robot = live.vehicle("Alsvinn")
    answer = live.api("viewer").post(
        "/api/v1/tasks/", json={"vehicle": robot["id"], "kind": "stop"}
    )
    assert answer.status_code == 403
    assert "viewer" in answer.json()["error"]


def test_the_task_panel_cancels_and_the_events_panel_acknowledges(open_page, live):
    live.reset()
    farmer = live.api()
    robot = live.vehicle("Alsvinn")
    route = farmer.get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"][0]
    task = farmer.post(
        "/api/v1/tasks/",
        json={
            "vehicle": robot["id"],
            "kind": "follow_waypoints",
            "params": {"route_id": route["id"]},
        },
    ).json()
    page = open_page()
    page.get_by_role("button", name="Tasks").click()
    card = page.locator(f'#tasks-panel .task[data-task="{task["id"]}"]')
    expect(card).to_have_attribute("data-state", "queued")
    card.get_by_role("button", name="Cancel").click()
    expect(card).to_have_attribute("data-state", "cancelled")

    farmer.post("/api/v1/tasks/", json={"vehicle": robot["id"], "kind": "stop"})
    page.get_by_role("tab", name="Events").click()
    event = page.locator("#events-panel .event.open", has_text="Stop").first
    expect(event).to_contain_text("Alsvinn")
    event_id = event.get_attribute("data-event")
    event.get_by_role("button", name="Acknowledge").click()
    expect(page.locator(f'#events-panel .event[data-event="{event_id}"]')).not_to_have_class(
        "event open"
    )
    # On a busy machine the API read can come before the acknowledgement is stored.
    wait_until(
        lambda: farmer.get(f"/api/v1/events/{event_id}/").json()["acknowledged"] is True,
        what="the event acknowledged on the server",
    )
