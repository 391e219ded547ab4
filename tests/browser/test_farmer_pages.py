"""The farmer's pages in the farmer's units, on every screen: km/h and what each
vehicle really has, the phone menu and Stop all on every page, events by weight
with Acknowledge all, and the upload page with the farm under the preview and a
robot sent along the route just saved."""

import re
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import PHONE, YARD, live_and_fresh

pytestmark = pytest.mark.browser

FILES = Path(__file__).resolve().parents[1] / "tasks" / "files"


def open_menu(page, name: str):
    page.locator(f'[data-vehicle-chip]:has-text("{name}")').click()
    sheet = page.locator("#vehicle-sheet")
    expect(sheet.locator("h2")).to_have_text(name)
    return sheet


def test_speeds_are_in_kmh_and_each_vehicle_shows_only_what_it_has(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    live.agents["Alsvinn"].report(YARD[0] + 0.00018, YARD[1] + 0.0011, speed=1.5, battery=81)
    sheet = open_menu(page, "Alsvinn")
    expect(sheet.locator(".facts")).to_contain_text("5.4 km/h")
    expect(sheet.locator(".facts")).not_to_contain_text("m/s")
    sheet.get_by_role("button", name="Close").click()
    # The station has no battery and no speed of its own to show.
    sheet = open_menu(page, "ACS")
    expect(sheet.locator(".facts dt")).not_to_contain_text(["Battery"])
    expect(sheet.locator(".facts")).not_to_contain_text("km/h")
    expect(sheet.locator(".facts")).not_to_contain_text("–")
    sheet.get_by_role("button", name="Close").click()
    # The manned tractor's battery, once.
    sheet = open_menu(page, "Arvaker")
    expect(sheet.locator(".battery-big")).to_have_text("Battery 64 %")
    expect(sheet.locator(".facts dt", has_text="Battery")).to_have_count(0)


def test_the_confirmation_says_behind_where_the_button_says_behind(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    sheet = open_menu(page, "Alsvinn")
    sheet.get_by_role("button", name="Follow leader").click()
    expect(sheet.get_by_label("Behind")).to_be_checked()
    sheet.get_by_role("button", name="Follow leader…").click()
    expect(sheet.locator(".confirm p")).to_have_text(
        "Alsvinn will follow Arvaker (behind, 7 m). Send it?"
    )


def test_on_a_phone_the_menu_reaches_every_page_and_stop_all_is_on_the_upload_page(open_page, live):
    live.reset()
    page = open_page(viewport=PHONE)
    upload = page.get_by_role("link", name="Upload")
    expect(upload).to_be_hidden()
    page.get_by_role("button", name="Menu").click()
    for name in ("Map", "Fleet", "Upload", "Sessions"):
        expect(page.get_by_role("link", name=name)).to_be_visible()
    expect(page.get_by_role("button", name="Log out")).to_be_visible()
    upload.click()
    page.wait_for_url("**/upload/")
    page.get_by_role("button", name="Stop all").click()
    expect(page.locator("#toast")).to_have_text(
        re.compile(r"^Stop all: \d+ vehicles told to stop\.$")
    )
    assert all(live.vehicle(name)["stop"] for name in ("Alsvinn", "Arvaker", "ACS"))
    live.reset()


def add_events(live, *kinds: str) -> None:
    """Events as the rules would have recorded them (test set-up, straight into the database)."""
    now = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S.%f")
    robot = live.vehicle("Alsvinn")["id"]
    with sqlite3.connect(live.server.db_path, timeout=10) as db:
        farm = db.execute("SELECT id FROM fleet_farm WHERE slug = 'apelsvoll'").fetchone()[0]
        db.execute("UPDATE vehicles_event SET acknowledged_at = ? WHERE farm_id = ?", (now, farm))
        for kind in kinds:
            db.execute(
                "INSERT INTO vehicles_event (farm_id, vehicle_id, kind, message, time,"
                " text_key, params) VALUES (?, ?, ?, ?, ?, '', '{}')",
                (farm, robot, kind, f"a {kind} for the test", now),
            )


def test_events_are_coloured_by_weight_and_acknowledged_all_at_once(open_page, live):
    live.reset()
    add_events(live, "task_succeeded", "battery_low", "task_failed")
    page = open_page()
    live_and_fresh(page, live)
    page.get_by_role("button", name="Events").first.click()
    panel = page.locator("#events-panel")
    for kind, weight in (
        ("Task succeeded", "info"),
        ("Battery low", "warning"),
        ("Task failed", "danger"),
    ):
        # The open ones: the panel also lists older events, acknowledged.
        expect(panel.locator(f'.event.open:has-text("{kind}")')).to_have_attribute(
            "data-severity", weight
        )
    # A success is not painted as an alarm.
    colour = panel.locator('.event.open:has-text("Task succeeded")').evaluate(
        "(e) => getComputedStyle(e).borderLeftColor"
    )
    alarm = panel.locator('.event.open:has-text("Task failed")').evaluate(
        "(e) => getComputedStyle(e).borderLeftColor"
    )
    assert colour != alarm
    panel.get_by_role("button", name="Acknowledge all (3)").click()
    expect(panel.locator(".event.open")).to_have_count(0)
    expect(page.locator("#event-count")).to_have_text("")
    events = live.api().get("/api/v1/events/", params={"farm": "apelsvoll", "open": 1}).json()
    assert events["results"] == []


def test_the_upload_page_shows_the_farm_and_sends_a_robot_along_the_saved_route(open_page, live):
    live.reset()
    page = open_page(path="/farms/apelsvoll/upload/")
    expect(page.locator("#upload-formats")).to_contain_text("GPX")
    # The farm under the preview: its fields and its vehicles, before any file.
    expect(page.locator("#upload-map .field-label").first).to_be_visible()
    expect(page.locator("#upload-map .upload-vehicle")).to_have_count(3)
    # The "no map pictures" note keeps inside the map, clear of the page's heading.
    note = page.locator(".notice")
    expect(note).to_be_visible()
    box, heading = note.bounding_box(), page.locator("#upload h1").bounding_box()
    assert (
        box["x"] >= heading["x"] + heading["width"] or box["y"] >= heading["y"] + heading["height"]
    )
    page.fill("#upload-name", "Headland from the office")
    page.set_input_files("#upload-file", str(FILES / "route.kmz"))
    expect(page.locator("#upload-status")).to_contain_text("4 waypoints")
    page.click("#upload-save")
    send = page.locator("#upload-send")
    expect(send).to_be_visible()
    send.get_by_label("Robot").select_option(label="Alsvinn")
    send.get_by_role("button", name="Follow waypoints…").click()
    expect(send.locator(".confirm p")).to_have_text(
        "Alsvinn will drive the route Headland from the office by itself. Send it?"
    )
    live.report_all()  # the robot has just been heard from: it takes the command at once
    send.get_by_role("button", name="Confirm").click()
    expect(send.locator(".result")).to_contain_text("Sent: Follow waypoints.")
    tasks = live.api().get("/api/v1/tasks/", params={"farm": "apelsvoll"}).json()["results"]
    newest = max(tasks, key=lambda t: t["id"])
    assert (newest["kind"], newest["vehicle"]) == (
        "follow_waypoints",
        live.vehicle("Alsvinn")["id"],
    )
    live.reset()


def test_a_running_route_is_drawn_ahead_of_the_robot_with_what_is_left(open_page, live):
    live.reset()
    farmer = live.api()
    routes = farmer.get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
    row = next(r for r in routes if r["name"] == "Row 1")
    robot = live.vehicle("Alsvinn")
    farmer.post(
        "/api/v1/tasks/",
        json={
            "vehicle": robot["id"],
            "kind": "follow_waypoints",
            "params": {"route_id": row["id"]},
        },
    ).raise_for_status()
    page = open_page()
    live_and_fresh(page, live)
    agent = live.agents["Alsvinn"]
    # On the first row, 81 m before its end: 81 + 28 + 122 m left, 145 s at 1.6 m/s.
    where = {"lat": 60.87065, "lon": 10.6125, "heading": 90, "speed": 1.6, "battery": 80}
    directive = agent.report(**where, state="following_waypoints")["directive"]
    status = {
        "task_id": directive["task_id"],
        "revision": directive["revision"],
        "status": "running",
        "progress": 0.2,
        "message": "row 1",
    }
    agent.report(**where, state="following_waypoints", task_status=[status])
    expect(page.locator("path.route-ahead")).to_have_count(1)
    page.get_by_role("button", name="Tasks").first.click()
    message = page.locator(f'#tasks-panel [data-task="{directive["task_id"]}"] .message')
    expect(message).to_have_text("row 1 · 231 m left, about 2 min")
    sheet = open_menu(page, "Alsvinn")
    expect(sheet.locator(".facts .left")).to_have_text("231 m left, about 2 min")
    live.reset()
