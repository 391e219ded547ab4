"""The farmer's live map in a real Chromium against a real fleet server (python -m fleet.server)."""

import time

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import DESKTOP, PASSWORDS, YARD, live_and_fresh, log_in

pytestmark = pytest.mark.browser


def marker(page, name: str):
    return page.locator(f'.vehicle[data-name="{name}"]')


def test_a_farmer_logs_in_and_lands_on_the_farm_map(browser, live):
    context = browser.new_context(viewport=DESKTOP)
    page = context.new_page()
    try:
        page.goto(live.url + "/farms/apelsvoll/")
        expect(page).to_have_url(f"{live.url}/login/?next=/farms/apelsvoll/")
        page.get_by_label("User name").fill("farmer")
        page.get_by_label("Password").fill("not the password")
        page.get_by_role("button", name="Log in").click()
        expect(page.get_by_role("alert")).to_contain_text("do not match")
        log_in(page, live.url, "farmer")
        expect(page).to_have_url(f"{live.url}/farms/apelsvoll/")
        expect(page.locator(".topbar h1")).to_have_text("NIBIO Apelsvoll")
    finally:
        context.close()
    assert PASSWORDS["farmer"] == "apelsvoll"


def test_the_demo_vehicles_appear_with_names_and_battery(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    for name in ("Arvaker", "Alsvinn", "ACS"):
        expect(marker(page, name)).to_be_visible()
    expect(marker(page, "Alsvinn").locator(".battery")).to_have_text("81 %")
    expect(marker(page, "Alsvinn")).to_have_attribute("data-status", "idle")
    expect(page.locator(".field-label", has_text="Storåker")).to_be_visible()
    expect(page.locator(".place.charging_station")).to_be_visible()


def test_an_agent_report_moves_a_marker_within_a_second(open_page, live):
    live.reset()
    page = open_page()
    alsvinn = marker(page, "Alsvinn")
    expect(alsvinn).to_be_visible()
    live_and_fresh(page, live)
    expect(alsvinn).to_have_attribute("data-status", "idle")
    lat, lon = YARD[0] + 0.0004, YARD[1] + 0.0012
    started = time.monotonic()
    live.agents["Alsvinn"].report(lat, lon, heading=135.0, speed=1.5, state="driving")
    expect(alsvinn).to_have_attribute("data-lat", str(lat), timeout=1000)
    print(f"report to marker: {(time.monotonic() - started) * 1000:.0f} ms")
    expect(alsvinn).to_have_attribute("data-status", "moving")
    assert "rotate(135deg)" in alsvinn.locator(".vehicle-body").get_attribute("style")


def test_a_robot_reporting_at_20_hz_reaches_the_browser_at_most_10_times_a_second(open_page, live):
    live.reset()
    page = open_page()
    expect(marker(page, "Alsvinn")).to_be_visible()
    page.evaluate("""() => {
        const link = window.fleet.link, original = link.onMessage;
        window.alsvinnMessages = 0;
        link.onMessage = (m) => {
            if (m.type === "vehicle" && m.name === "Alsvinn") window.alsvinnMessages += 1;
            original(m);
        };
    }""")
    robot, sent, started = live.agents["Alsvinn"], 0, time.monotonic()
    while time.monotonic() - started < 2.0:
        sent += 1
        robot.report(YARD[0] + 0.0001, YARD[1] + 0.0011 + sent * 0.00002, speed=1.5)
        time.sleep(0.05)
    elapsed = time.monotonic() - started
    last_lon = YARD[1] + 0.0011 + sent * 0.00002
    # Newest wins: the last position always arrives, however many were skipped.
    expect(marker(page, "Alsvinn")).to_have_attribute("data-lon", str(last_lon), timeout=1000)
    received = page.evaluate("window.alsvinnMessages")
    print(f"{sent} reports in {elapsed:.1f} s, {received} reached the browser")
    assert received < sent
    assert received <= elapsed / 0.1 + 2, "at most one message per LIVE_MIN_INTERVAL (0.1 s)"
