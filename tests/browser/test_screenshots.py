"""The dashboard's pictures in docs/screenshots/, made by the browser suite.

Run with UPDATE_SCREENSHOTS=1 to write them; otherwise this is skipped (the
pictures are for people, not a check).
"""

import os
import threading
from contextlib import contextmanager
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import DESKTOP, PHONE, YARD

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not os.environ.get("UPDATE_SCREENSHOTS"), reason="set UPDATE_SCREENSHOTS=1 to write them"
    ),
]

FOLDER = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


def stage(live) -> None:
    """A working morning: the robot on its rows, the tractor beside it, the station at the wall."""
    live.reset()
    lat, lon = YARD
    for step in range(12):
        live.agents["Alsvinn"].report(
            lat - 0.0001,
            lon + 0.0012 + step * 0.00012,
            heading=90,
            speed=1.6,
            battery=81,
            state="following_waypoints",
        )
        live.agents["Arvaker"].report(
            lat + 0.0003 + step * 0.00003,
            lon + 0.0010 + step * 0.0001,
            heading=68,
            speed=2.1,
            battery=64,
            state="driving",
        )
    live.agents["ACS"].report(lat, lon + 0.00018, heading=0, battery=100, state="at_wall")


def running_task(live) -> None:
    farmer = live.api()
    robot = live.vehicle("Alsvinn")
    route = next(
        r
        for r in farmer.get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
        if r["name"] == "Row 1"
    )
    farmer.post(
        "/api/v1/tasks/",
        json={
            "vehicle": robot["id"],
            "kind": "follow_waypoints",
            "params": {"route_id": route["id"]},
        },
    )
    agent = live.agents["Alsvinn"]
    directive = agent.report(
        YARD[0] - 0.0001,
        YARD[1] + 0.0027,
        heading=90,
        speed=1.6,
        battery=80,
        state="following_waypoints",
    )["directive"]
    agent.report(
        YARD[0] - 0.0001,
        YARD[1] + 0.0027,
        heading=90,
        speed=1.6,
        battery=80,
        state="following_waypoints",
        task_status=[
            {
                "task_id": directive["task_id"],
                "revision": directive["revision"],
                "status": "running",
                "progress": 0.42,
                "message": "",  # as this project's robot reports a route: progress only
            }
        ],
    )


@contextmanager
def still_reporting(live):
    """The vehicles keep reporting while the pictures are taken, so none turns grey."""
    done = threading.Event()

    def report():
        while not done.wait(1.0):
            for name in ("Alsvinn", "Arvaker", "ACS"):
                last = live.agents[name].last_sample
                live.agents[name].report(**last)

    thread = threading.Thread(target=report, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def shoot(page, name: str) -> None:
    page.wait_for_timeout(400)  # let Leaflet finish its pan and the trail settle
    page.screenshot(path=str(FOLDER / f"{name}.png"))


def test_desktop_screenshots(open_page, live):
    FOLDER.mkdir(parents=True, exist_ok=True)
    stage(live)
    running_task(live)
    with still_reporting(live):
        desktop(open_page)


def desktop(open_page):
    page = open_page(viewport=DESKTOP)
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    page.get_by_role("button", name="Tasks").click()
    expect(page.locator("#tasks-panel .task.state-running")).to_be_visible()
    shoot(page, "dashboard-desktop")
    page.locator('.vehicle[data-name="Alsvinn"]').click()
    page.locator("#vehicle-sheet").get_by_role("button", name="Follow waypoints").click()
    page.locator("#vehicle-sheet").get_by_role("button", name="Follow waypoints…").click()
    shoot(page, "dashboard-desktop-menu")
    fleet = open_page(viewport=DESKTOP, path="/farms/apelsvoll/fleet/")
    expect(fleet.locator("#vehicles tr[data-vehicle]")).not_to_have_count(0)
    shoot(fleet, "fleet-desktop")


def test_phone_screenshots(open_page, live):
    FOLDER.mkdir(parents=True, exist_ok=True)
    stage(live)
    with still_reporting(live):
        phone(open_page)


def phone(open_page):
    page = open_page(viewport=PHONE)
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    shoot(page, "dashboard-phone")
    page.locator('.vehicle[data-name="Alsvinn"]').tap()
    expect(page.locator("#vehicle-sheet")).to_be_visible()
    shoot(page, "dashboard-phone-menu")


def test_tablet_and_stop_screenshots(open_page, live):
    """A tablet with the menu beside its robot; after Stop all, a phone with the Stop
    in force (Release in the menu, Release all beside Stop all), the robot docked."""
    FOLDER.mkdir(parents=True, exist_ok=True)
    stage(live)
    with still_reporting(live):
        page = open_page(viewport={"width": 768, "height": 1024})
        expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
        page.get_by_role("navigation", name="Vehicles").get_by_role(
            "button", name="Alsvinn"
        ).click()
        expect(page.locator("#vehicle-sheet")).to_be_visible()
        shoot(page, "dashboard-tablet-menu")
        live.agents["Alsvinn"].report(
            YARD[0], YARD[1] + 0.00018, heading=0, battery=41, state="charging"
        )
        live.api().post("/api/v1/farms/apelsvoll/stop-all")
        phone_page = open_page(viewport=PHONE)
        expect(phone_page.get_by_role("button", name="Release all")).to_be_visible()
        phone_page.locator('.vehicle[data-name="ACS"]').tap()
        expect(phone_page.locator("#vehicle-sheet .stop-note")).to_be_visible()
        shoot(phone_page, "dashboard-phone-stopped")
    live.reset()


# Each page as a Norwegian and an English farmer sees it: docs/screenshots/<page>-<lang>.png.
PAGES = {
    "dashboard": ("/farms/apelsvoll/", DESKTOP),
    "fleet": ("/farms/apelsvoll/fleet/", DESKTOP),
    "upload": ("/farms/apelsvoll/upload/", DESKTOP),
    "sessions": ("/farms/apelsvoll/analysis/", DESKTOP),
    "work": ("/farms/apelsvoll/work/", DESKTOP),
    "cab": ("/cab/{tractor}/", {"width": 768, "height": 1024}),
    "phone-menu": ("/farms/apelsvoll/", PHONE),
}


@pytest.mark.parametrize("language", ["nb", "en"])
def test_every_page_in_both_languages(browser, sessions, live, language):
    FOLDER.mkdir(parents=True, exist_ok=True)
    stage(live)
    running_task(live)
    tractor = live.vehicle("Arvaker")["id"]
    with still_reporting(live):
        for name, (path, viewport) in PAGES.items():
            context = browser.new_context(
                viewport=viewport,
                locale={"nb": "nb-NO", "en": "en-GB"}[language],
                storage_state=sessions("farmer"),
                has_touch=viewport == PHONE,
                is_mobile=viewport == PHONE,
            )
            page = context.new_page()
            page.set_default_timeout(15_000)
            page.goto(live.url + path.format(tractor=tractor))
            wait = {"timeout": 15_000}  # a busy machine: these are pictures, not timings
            expect(page.locator("html")).to_have_attribute("lang", language, **wait)
            if name in ("dashboard", "phone-menu"):
                expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible(**wait)
            if name == "dashboard":
                page.locator("#open-tasks").click()
                expect(page.locator("#tasks-panel .task.state-running")).to_be_visible(**wait)
            if name == "phone-menu":
                page.locator("#menu-toggle").click()
            if name == "fleet":
                expect(page.locator("#vehicles tr[data-vehicle]")).not_to_have_count(0, **wait)
            if name == "upload":
                expect(page.locator("#upload-map .upload-vehicle")).not_to_have_count(0, **wait)
            shoot(page, f"{name}-{language}")
            context.close()
    live.reset()
