"""Drawing a field's boundary and its entry and exit points on the map saves a Field."""

import pytest
from playwright.sync_api import expect

pytestmark = pytest.mark.browser


def tap(page, x: int, y: int) -> None:
    # At a person's pace: Leaflet.draw ignores a click within 50 ms of the last one.
    page.wait_for_timeout(150)
    page.mouse.click(x, y)


def test_drawing_a_boundary_with_entry_and_exit_saves_a_field(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    page.get_by_role("button", name="Draw field").click()
    expect(page.locator('#draw-sheet [data-step="boundary"]')).to_be_visible()
    # Beyond the fence on the right of the map, where nothing else is drawn.
    corners = [(980, 250), (1120, 250), (1120, 420), (980, 420)]
    for x, y in [*corners, corners[0]]:
        tap(page, x, y)
    expect(page.locator('#draw-sheet [data-step="entry"]')).to_be_visible()
    tap(page, 985, 335)
    expect(page.locator('#draw-sheet [data-step="exit"]')).to_be_visible()
    tap(page, 1115, 335)
    page.get_by_label("Name of the field").fill("Nyåker")
    page.get_by_role("button", name="Save field").click()
    expect(page.locator("#toast")).to_contain_text("Field Nyåker saved")
    expect(page.locator(".field-label", has_text="Nyåker")).to_be_visible()
    fields = live.api().get("/api/v1/fields/", params={"farm": "apelsvoll"}).json()["results"]
    field = next(f for f in fields if f["name"] == "Nyåker")
    assert field["area_ha"] > 0
    assert field["entry_lat"] is not None and field["exit_lat"] is not None
    assert field["entry_lon"] < field["exit_lon"], "entry on the west side, exit on the east"
