"""Every vehicle and place can be opened at any zoom: a robot docked on the charging
station does not hide it, the vehicle bar opens any menu, and on a tablet the menu
never covers the vehicle it commands."""

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import DESKTOP, PHONE, PLACED, YARD, drawn_where_placed, live_and_fresh
from tests.browser.test_cab import TABLET

pytestmark = pytest.mark.browser

STATION = PLACED["ACS"]
ZOOMS = [14, 16, 18, 20]


def dock_the_robot(live, page) -> None:
    """Alsvinn stands on the station, as it does while it charges (a metre off it),
    and the map has drawn it there."""
    live.agents["Alsvinn"].report(STATION[0] - 0.00001, STATION[1], heading=0, state="charging")
    robot = page.locator('.vehicle[data-name="Alsvinn"]')
    expect(robot).to_have_attribute("data-lat", str(STATION[0] - 0.00001))


def overlap(a: dict, b: dict) -> bool:
    return (
        a["x"] < b["x"] + b["width"]
        and b["x"] < a["x"] + a["width"]
        and a["y"] < b["y"] + b["height"]
        and b["y"] < a["y"] + a["height"]
    )


WHOLE_PICTURE_TAPPABLE = """(face) => {
  const box = face.getBoundingClientRect();
  const points = [[0.5, 0.5], [0.2, 0.2], [0.8, 0.2], [0.2, 0.8], [0.8, 0.8]];
  return points.every(([fx, fy]) => {
    const hit = document.elementFromPoint(box.left + fx * box.width, box.top + fy * box.height);
    return hit !== null && face.contains(hit);
  });
}"""


def at_zoom(page, zoom: float) -> None:
    page.evaluate(f"fleet.map.setView([{STATION[0]}, {STATION[1]}], {zoom}, {{animate: false}})")
    # The spread is laid out on the next frame; wait for it to have happened.
    page.wait_for_function("() => new Promise((done) => requestAnimationFrame(() => done(true)))")


@pytest.mark.parametrize("viewport", [PHONE, DESKTOP], ids=["phone", "desktop"])
def test_the_station_opens_with_a_tap_while_a_robot_is_docked_on_it(open_page, live, viewport):
    live.reset()
    page = open_page(viewport=viewport)
    live_and_fresh(page, live)
    dock_the_robot(live, page)
    station = page.locator('.vehicle[data-name="ACS"]')
    robot = page.locator('.vehicle[data-name="Alsvinn"]')
    sheet = page.locator("#vehicle-sheet")
    for zoom in ZOOMS:
        at_zoom(page, zoom)
        expect(station).to_have_attribute("data-spread", "true")
        assert not overlap(station.bounding_box(), robot.bounding_box()), zoom
        # Nothing lies over either picture: a tap anywhere on it reaches it.
        assert station.evaluate(WHOLE_PICTURE_TAPPABLE), zoom
        assert robot.evaluate(WHOLE_PICTURE_TAPPABLE), zoom
        if viewport == PHONE:
            station.tap()
        else:
            station.click()
        expect(sheet.locator("h2")).to_have_text("ACS")
        expect(sheet.get_by_role("button", name="Plug cable", exact=True)).to_be_enabled()
        sheet.get_by_role("button", name="Close").click()
        robot.click()
        expect(sheet.locator("h2")).to_have_text("Alsvinn")
        sheet.get_by_role("button", name="Close").click()


def test_the_place_under_the_station_opens_too(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    dock_the_robot(live, page)
    at_zoom(page, 17)
    place = page.locator(".place.charging_station")
    for other in ("ACS", "Alsvinn"):
        box = page.locator(f'.vehicle[data-name="{other}"]').bounding_box()
        assert not overlap(place.bounding_box(), box), other
    place.click()
    expect(page.locator(".place-card")).to_contain_text("Charging station")


def test_the_vehicle_bar_opens_any_vehicles_menu_and_shows_its_status(open_page, live):
    live.reset()
    page = open_page(viewport=PHONE)
    live_and_fresh(page, live)
    bar = page.get_by_role("navigation", name="Vehicles")
    for name in ("ACS", "Alsvinn", "Arvaker"):
        chip = bar.get_by_role("button", name=name)
        expect(chip).to_have_attribute("data-status", "idle" if name != "Arvaker" else "idle")
        chip.tap()
        expect(page.locator("#vehicle-sheet h2")).to_have_text(name)
    live.agents["Alsvinn"].report(YARD[0], YARD[1] + 0.001, speed=1.5, state="following_waypoints")
    expect(bar.get_by_role("button", name="Alsvinn")).to_have_attribute("data-status", "moving")


ROBOT_BESIDE_THE_MENU = """() => {
  const robot = document.querySelector('.vehicle[data-name="Alsvinn"]').getBoundingClientRect();
  return robot.left > document.querySelector("#vehicle-sheet").getBoundingClientRect().right;
}"""


def test_on_a_tablet_the_menu_never_covers_the_vehicle_it_commands(open_page, live):
    live.reset()
    page = open_page(viewport={"width": 768, "height": 1024})
    live_and_fresh(page, live)
    drawn_where_placed(page, "Alsvinn")  # not still where the test before left it
    robot = page.locator('.vehicle[data-name="Alsvinn"]')
    # Put the robot where the menu will be (the left of the screen), then open it.
    page.evaluate(
        "() => { const at = fleet.map.latLngToContainerPoint(fleet.vehicles.vehicle("
        f"{live.vehicle('Alsvinn')['id']})); fleet.map.panBy([at.x - 150, at.y - 300],"
        " {animate: false}); }"
    )
    assert robot.bounding_box()["x"] < 300
    page.get_by_role("navigation", name="Vehicles").get_by_role("button", name="Alsvinn").click()
    sheet = page.locator("#vehicle-sheet")
    expect(sheet.locator("h2")).to_have_text("Alsvinn")
    # The map pans the robot out from under the menu (a pan takes a few frames).
    page.wait_for_function(ROBOT_BESIDE_THE_MENU)
    # A taller menu with a route drawn: the route and the robot fit beside the menu.
    sheet.get_by_role("button", name="Follow waypoints").click()
    expect(page.locator("path.route-preview")).to_have_count(1)
    page.wait_for_function(ROBOT_BESIDE_THE_MENU)


def test_the_tablet_cab_layout_is_unaffected(open_page, live):
    """The vehicle bar is the map's: the cab page stays one column at 800 x 1280."""
    live.reset()
    tractor = live.vehicle("Arvaker")
    page = open_page("farmer", TABLET, f"/cab/{tractor['id']}/")
    expect(page.locator("#cab-advice")).to_be_visible()
    assert page.locator(".vehicle-bar").count() == 0
