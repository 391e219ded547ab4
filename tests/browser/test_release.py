"""Every Stop can be released: the manned tractor after Stop all, by the API and the menu,
with the cab page showing the Stop while it is in force; Release all after Stop all."""

import re

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import PHONE, YARD
from tests.browser.test_cab import TABLET
from tests.browser.test_menus import open_menu

pytestmark = pytest.mark.browser


def stop_all(live) -> None:
    # Three demo vehicles, and any another test added to the farm.
    assert live.api().post("/api/v1/farms/apelsvoll/stop-all").json()["stopped"] >= 3


def tractor_hears(live) -> dict:
    return live.agents["Arvaker"].report(YARD[0] + 0.00054, YARD[1] + 0.0015, state="idle")


def test_the_tractor_is_released_through_the_api_and_the_cab_shows_the_stop_meanwhile(
    open_page, live
):
    live.reset()
    tractor = live.vehicle("Arvaker")
    stop_all(live)
    assert tractor_hears(live)["stop"] is True
    cab = open_page("farmer", TABLET, f"/cab/{tractor['id']}/")
    stop = cab.locator("#cab-stop")
    expect(stop).to_be_visible()
    expect(stop).to_contain_text("STOP")
    expect(stop).to_contain_text("Stopped by farmer (Stop all) at ")
    assert (
        float(stop.locator(".big").evaluate("e => parseFloat(getComputedStyle(e).fontSize)")) >= 48
    )

    answer = live.api().post("/api/v1/tasks/", json={"vehicle": tractor["id"], "kind": "release"})
    assert answer.status_code == 200 and answer.json() == {"released": 1}
    assert tractor_hears(live)["stop"] is False
    expect(stop).to_be_hidden(timeout=3000)
    again = live.api().post("/api/v1/tasks/", json={"vehicle": tractor["id"], "kind": "release"})
    assert again.status_code == 400 and "not stopped" in again.json()["error"]
    viewer = live.api("viewer").post(
        "/api/v1/tasks/", json={"vehicle": tractor["id"], "kind": "release"}
    )
    assert viewer.status_code == 403


@pytest.mark.parametrize("viewport", [PHONE, None], ids=["phone", "desktop"])
def test_the_tractor_is_released_from_its_menu_after_a_confirmation(open_page, live, viewport):
    live.reset()
    stop_all(live)
    page = open_page(viewport=viewport)
    sheet = open_menu(page, "Arvaker")
    note = sheet.locator(".stop-note")
    expect(note).to_contain_text("Stopped by farmer (Stop all)")
    note.get_by_role("button", name="Release").click()
    expect(sheet.locator(".notes .confirm")).to_contain_text("Release Arvaker?")
    assert tractor_hears(live)["stop"] is True, "nothing is sent before the farmer confirms"
    sheet.locator(".notes .confirm").get_by_role("button", name="Release").click()
    expect(sheet.get_by_role("status")).to_contain_text("Arvaker is released")
    assert tractor_hears(live)["stop"] is False
    expect(note).to_have_count(0)


def test_release_all_follows_stop_all_on_screen_and_asks_first(open_page, live):
    live.reset()
    page = open_page()
    release_all = page.get_by_role("button", name="Release all")
    expect(release_all).to_be_hidden()
    page.get_by_role("button", name="Stop all").click()
    expect(release_all).to_be_visible()
    release_all.click()
    box = page.locator("#release-all-confirm")
    expect(box).to_contain_text("They stay still until you give them a task")
    box.get_by_role("button", name="Release all").click()
    expect(page.locator("#toast")).to_contain_text(re.compile(r"[3-9] vehicles released"))
    expect(release_all).to_be_hidden()
    for name in ("Alsvinn", "Arvaker", "ACS"):
        assert live.agents[name].report(YARD[0], YARD[1] + 0.0002)["stop"] is False, name
