"""Drawing a field's boundary and its entry and exit points on the map saves a Field."""

import re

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


def test_a_corner_can_be_undone_and_a_field_over_the_fence_is_warned_before_saving(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    corners = [(980, 250), (1120, 250), (1120, 420), (980, 420)]
    # A neighbour's field where the new one will be drawn: its overlap must be named.
    ring = page.evaluate(
        "(points) => points.map(([x, y]) => { const at = fleet.map.mouseEventToLatLng("
        "{ clientX: x, clientY: y }); return [at.lng, at.lat]; })",
        corners,
    )
    farmer = live.api()
    neighbour = farmer.post(
        "/api/v1/fields/",
        json={
            "farm": "apelsvoll",
            "name": "Hagen",
            "boundary": {"type": "Polygon", "coordinates": [ring + [ring[0]]]},
        },
    )
    assert neighbour.status_code == 201, neighbour.text
    page.get_by_role("button", name="Draw field").click()
    vertices = page.locator(".leaflet-editing-icon")
    tap_until(page, 980, 250, lambda t: expect(vertices).to_have_count(1, timeout=t))
    tap_until(page, 700, 700, lambda t: expect(vertices).to_have_count(2, timeout=t))
    page.get_by_role("button", name="Undo last corner").click()
    expect(vertices).to_have_count(1)
    for n, (x, y) in enumerate(corners[1:], start=1):
        tap_until(page, x, y, lambda t, n=n: expect(vertices).to_have_count(n + 1, timeout=t))
    entry_step = page.locator('#draw-sheet [data-step="entry"]')
    tap_until(page, *corners[0], lambda t: expect(entry_step).to_be_visible(timeout=t))
    fence = page.locator("#draw-checks .warning", has_text="outside the farm's fence")
    expect(fence).to_have_text(re.compile(r"^\d+\.\d ha of it lies outside the farm's fence"))
    overlap = page.locator("#draw-checks .warning", has_text="It overlaps Hagen")
    expect(overlap).to_have_text(re.compile(r"^It overlaps Hagen by \d+\.\d ha"))
    farmer.delete(f"/api/v1/fields/{neighbour.json()['id']}/")


def test_a_saved_fields_corners_are_moved_with_the_same_checks(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    farmer = live.api()
    fields = farmer.get("/api/v1/fields/", params={"farm": "apelsvoll"}).json()["results"]
    field = fields[0]
    page.evaluate(
        "(name) => fleet.map.fitBounds(L.geoJSON(fleet.store.fields.find((f) => f.name === name)"
        ".boundary).getBounds(), { padding: [120, 120] })",
        field["name"],
    )
    page.locator("path.field-shape").first.dispatch_event("click")
    sheet = page.locator("#draw-sheet")
    expect(sheet.locator("h2")).to_contain_text("Change ")
    page.wait_for_function("() => !fleet.map._animatingZoom")  # the corners stay put
    corner = page.locator(".leaflet-editing-icon").first
    expect(corner).to_be_visible()
    box = corner.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 40, box["y"] + 30, steps=8)
    page.mouse.up()
    sheet.get_by_role("button", name="Save changes").click()
    expect(page.locator("#toast")).to_contain_text("saved")
    after = farmer.get(f"/api/v1/fields/{field['id']}/").json()
    assert after["boundary"] != field["boundary"]
    farmer.patch(f"/api/v1/fields/{field['id']}/", json={"boundary": field["boundary"]})
