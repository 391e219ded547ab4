"""Drawing a field's boundary and its entry and exit points on the map saves a Field."""

import pytest
from playwright.sync_api import expect

pytestmark = pytest.mark.browser


def tap(page, x: int, y: int) -> None:
    # At a person's pace: Leaflet.draw ignores a click within 50 ms of the last one.
    page.wait_for_timeout(150)
    page.mouse.click(x, y)


def tap_until(page, x: int, y: int, taken) -> None:
    """Tap again if Leaflet.draw let the tap pass, as a farmer would: on a busy page
    its 50 ms guard after a corner can outlast the next tap. `taken` is the
    expectation that shows the tap was taken."""
    for _ in range(3):
        tap(page, x, y)
        try:
            taken(1000)
            return
        except AssertionError:
            continue
    raise AssertionError(f"the map did not take a tap at ({x}, {y}) in three")


def test_drawing_a_boundary_with_entry_and_exit_saves_a_field(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    page.get_by_role("button", name="Draw field").click()
    expect(page.locator('#draw-sheet [data-step="boundary"]')).to_be_visible()
    # Beyond the fence on the right of the map, where nothing else is drawn.
    corners = [(980, 250), (1120, 250), (1120, 420), (980, 420)]
    vertices = page.locator(".leaflet-editing-icon")
    for n, (x, y) in enumerate(corners):
        tap_until(page, x, y, lambda t, n=n: expect(vertices).to_have_count(n + 1, timeout=t))
    entry_step = page.locator('#draw-sheet [data-step="entry"]')
    tap_until(page, *corners[0], lambda t: expect(entry_step).to_be_visible(timeout=t))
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
