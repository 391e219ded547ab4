"""The dashboard's pictures in docs/screenshots/, made by the browser suite.

Run with UPDATE_SCREENSHOTS=1 to write them; otherwise this is skipped (the
pictures are for people, not a check).
"""

import os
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


def stage(live):
    live.agents["Alsvinn"].report(
        YARD[0] + 0.0001,
        YARD[1] + 0.0028,
        heading=92,
        speed=1.6,
        battery=81,
        state="following_waypoints",
    )
    live.agents["Arvaker"].report(
        YARD[0] + 0.0005, YARD[1] + 0.0022, heading=60, speed=2.1, battery=64, state="driving"
    )
    live.agents["ACS"].report(YARD[0], YARD[1] + 0.00018, heading=0, battery=100, state="at_wall")


@pytest.mark.parametrize(
    "name,viewport", [("dashboard-desktop", DESKTOP), ("dashboard-phone", PHONE)]
)
def test_screenshot(open_page, live, name, viewport):
    FOLDER.mkdir(parents=True, exist_ok=True)
    stage(live)
    page = open_page(viewport=viewport)
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    page.wait_for_timeout(500)
    page.screenshot(path=str(FOLDER / f"{name}.png"))
    page.locator('.vehicle[data-name="Alsvinn"]').click()
    expect(page.locator("#vehicle-sheet")).to_be_visible()
    page.screenshot(path=str(FOLDER / f"{name}-menu.png"))
