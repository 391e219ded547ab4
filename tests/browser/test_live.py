"""What the live link shows: only this farm's vehicles, offline vehicles in grey,
and a visible banner while the link is down, then a reconnect by itself."""

import time

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import YARD, live_and_fresh

pytestmark = pytest.mark.browser


def test_a_second_farms_vehicles_never_appear(open_page, live):
    live.reset()
    page = open_page()
    alsvinn = page.locator('.vehicle[data-name="Alsvinn"]')
    expect(alsvinn).to_be_visible()
    live.agents["Robbie"].report(YARD[0] + 0.0002, YARD[1] + 0.0009, speed=1.0)
    # Sent after Robbie's: once Alsvinn has moved, Robbie's message would have come first.
    live.agents["Alsvinn"].report(YARD[0] + 0.0002, YARD[1] + 0.0010)
    expect(alsvinn).to_have_attribute("data-lat", str(YARD[0] + 0.0002))
    expect(page.locator('.vehicle[data-name="Robbie"]')).to_have_count(0)
    assert page.get_by_text("Robbie").count() == 0
    assert page.goto(live.url + "/farms/nordgard/").status == 404


def test_the_other_farm_sees_its_own_robot_and_nothing_of_apelsvoll(open_page, live):
    live.reset()
    page = open_page("outsider", path="/farms/nordgard/")
    expect(page.locator('.vehicle[data-name="Robbie"]')).to_be_visible()
    expect(page.locator(".vehicle")).to_have_count(1)


def test_a_vehicle_that_stops_reporting_turns_grey_within_offline_after(open_page, live):
    live.reset()
    page = open_page()
    alsvinn = page.locator('.vehicle[data-name="Alsvinn"]')
    live_and_fresh(page, live)
    expect(alsvinn).to_have_attribute("data-status", "idle")
    last_report = time.monotonic()
    live.agents["Alsvinn"].report(YARD[0] + 0.00018, YARD[1] + 0.0011)
    # OFFLINE_AFTER is 5 s; the page checks twice a second, so 7 s is a safe deadline.
    expect(alsvinn).to_have_attribute("data-status", "offline", timeout=7000)
    grey_after = time.monotonic() - last_report
    print(f"grey after {grey_after:.1f} s")
    assert grey_after >= 4.0, "a vehicle must not turn grey while it is still reporting"
    live.agents["Alsvinn"].report(YARD[0] + 0.00018, YARD[1] + 0.0011)
    # Back from grey with the next report (2 s: the whole suite loads this 2-core machine).
    expect(alsvinn).to_have_attribute("data-status", "idle", timeout=2000)


def test_a_lost_link_shows_a_banner_and_reconnects_by_itself(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator("#link-dot")).to_have_attribute("data-state", "live")
    page.evaluate("window.fleet.link.socket.close()")
    banner = page.locator("#link-banner")
    expect(banner).to_be_visible()
    expect(banner).to_contain_text("Connection lost")
    expect(banner).to_be_hidden(timeout=4000)
    expect(page.locator("#link-dot")).to_have_attribute("data-state", "live")
    # Live again: a report still moves the marker.
    live.agents["Alsvinn"].report(YARD[0] + 0.0003, YARD[1] + 0.0011)
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_have_attribute(
        "data-lat", str(YARD[0] + 0.0003), timeout=1000
    )


def test_a_page_whose_session_ended_offers_the_login_instead_of_retrying(open_page, live):
    page = open_page()
    expect(page.locator("#link-dot")).to_have_attribute("data-state", "live")
    page.context.clear_cookies()  # as if the session expired or was logged out elsewhere
    page.evaluate("window.fleet.link.socket.close()")
    banner = page.locator("#link-banner")
    expect(banner).to_contain_text("You are logged out", timeout=8000)
    expect(banner.get_by_role("link", name="Log in again")).to_have_attribute(
        "href", "/login/?next=%2Ffarms%2Fapelsvoll%2F"
    )
