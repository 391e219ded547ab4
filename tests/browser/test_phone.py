"""The phone layout (360 x 740): the map fills the screen, menus and panels are
bottom sheets, and every button is big enough for a gloved thumb."""

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import PHONE

pytestmark = pytest.mark.browser
THUMB_PX = 44


def test_the_phone_layout_works_at_360_by_740(open_page, live):
    live.reset()
    page = open_page(viewport=PHONE)
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"]
    box = page.locator("#map").bounding_box()
    assert box["width"] == PHONE["width"]
    assert box["y"] + box["height"] == PHONE["height"]
    assert box["height"] >= PHONE["height"] - 70, "the map fills the screen below the bar"
    stop_all = page.get_by_role("button", name="Stop all")
    expect(stop_all).to_be_in_viewport()
    assert stop_all.bounding_box()["height"] >= THUMB_PX

    page.locator('.vehicle[data-name="Alsvinn"]').tap()
    sheet = page.locator("#vehicle-sheet")
    expect(sheet).to_be_visible()
    sheet_box = sheet.bounding_box()
    assert sheet_box["x"] == 0 and sheet_box["width"] == PHONE["width"]
    assert sheet_box["y"] + sheet_box["height"] == PHONE["height"], "a bottom sheet"
    for button in sheet.locator(".menu button").all():
        size = button.bounding_box()
        assert size["height"] >= THUMB_PX and size["width"] >= THUMB_PX
    expect(sheet.get_by_role("button", name="Stop", exact=True)).to_be_in_viewport()
    robot_box = page.locator('.vehicle[data-name="Alsvinn"]').bounding_box()
    assert robot_box["y"] + robot_box["height"] <= sheet_box["y"], "the robot stays in sight"

    sheet.get_by_role("button", name="Close").tap()
    page.get_by_role("button", name="Tasks").tap()
    panel = page.locator("#side-panel")
    expect(panel).to_be_visible()
    panel_box = panel.bounding_box()
    assert panel_box["width"] == PHONE["width"]
    assert panel_box["y"] + panel_box["height"] == PHONE["height"]
