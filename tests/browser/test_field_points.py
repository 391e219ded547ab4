"""An operator moves a saved field's entry and exit points on the map: the entry by
dragging its IN marker, the exit with "Set exit" and a tap; both are stored and the map
shows them at their new place after a reload."""

import pytest
from playwright.sync_api import expect

from agents import demo_farm
from fleet.shapes import geodesic_distances_m
from tests.browser.conftest import PHONE

pytestmark = pytest.mark.browser

FIELD = "Bekkeåker"  # south of the yard, where no vehicle stands on it
NEW_EXIT_M = (180, -150)  # well inside it, metres east and north of the yard


def open_field(page, live, user: str = "operator") -> dict:
    """Tap the field on the map, as the farmer would, and wait for its sheet."""
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    fields = live.api(user).get("/api/v1/fields/", params={"farm": "apelsvoll"}).json()["results"]
    field = next(f for f in fields if f["name"] == FIELD)
    shown = page.evaluate("fleet.store.fields.map((f) => f.name)")
    page.locator("path.field-shape").nth(shown.index(FIELD)).dispatch_event("click")
    expect(page.locator("#draw-sheet h2")).to_have_text(f"Change {FIELD}")
    settled(page)
    return field


def settled(page) -> None:
    """The map has stopped zooming: what is on the screen stays where it is."""
    page.wait_for_function("() => !fleet.map._animatingZoom")


def on_screen(page, lat: float, lon: float) -> tuple[float, float]:
    """Where a point of the map is on the page, in CSS pixels."""
    return page.evaluate(
        "([lat, lon]) => { const at = fleet.map.latLngToContainerPoint([lat, lon]);"
        " const box = fleet.map.getContainer().getBoundingClientRect();"
        " return [box.left + at.x, box.top + at.y]; }",
        [lat, lon],
    )


def centre(locator) -> tuple[float, float]:
    box = locator.bounding_box()
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def metres_between(a: tuple[float, float], b: tuple[float, float]) -> float:
    return float(geodesic_distances_m(a[0], a[1], [b[0]], [b[1]])[0])


def test_an_operator_moves_entry_and_exit_and_the_map_shows_them_after_a_reload(open_page, live):
    live.reset()
    page = open_page("operator")
    field = open_field(page, live)
    before_entry = (field["entry_lat"], field["entry_lon"])
    entry = page.locator(".point-icon.editing .point.entry")
    expect(entry).to_be_visible()
    # The entry: dragged 60 px to the east, into the field.
    x, y = centre(entry)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 60, y, steps=8)
    page.mouse.up()
    dragged_to = page.evaluate(
        "([x, y]) => { const box = fleet.map.getContainer().getBoundingClientRect();"
        " const at = fleet.map.containerPointToLatLng([x - box.left, y - box.top]);"
        " return [at.lat, at.lng]; }",
        [x + 60, y],
    )
    # The exit: "Set exit", then a tap on the map where it should go.
    sheet = page.locator("#draw-sheet")
    sheet.get_by_role("button", name="Set exit").click()
    expect(sheet.locator("[data-placing]")).to_contain_text("Tap where vehicles leave")
    new_exit = demo_farm.latlon(*NEW_EXIT_M)
    page.mouse.click(*on_screen(page, *new_exit))
    expect(sheet.locator("[data-placing]")).to_have_text("")
    expect(sheet.get_by_role("button", name="Set exit")).to_have_attribute("aria-pressed", "false")
    sheet.get_by_role("button", name="Save changes").click()
    expect(page.locator("#toast")).to_contain_text(f"Field {FIELD} saved")

    after = live.api("operator").get(f"/api/v1/fields/{field['id']}/").json()
    stored_entry, stored_exit = (
        (after["entry_lat"], after["entry_lon"]),
        (
            after["exit_lat"],
            after["exit_lon"],
        ),
    )
    assert after["boundary"] == field["boundary"], "the corners were not touched"
    assert metres_between(stored_entry, before_entry) > 5, "the entry moved"
    assert metres_between(stored_entry, tuple(dragged_to)) < 1.5
    assert metres_between(stored_exit, new_exit) < 1.5

    page.reload()
    expect(page.locator('.vehicle[data-name="Alsvinn"]')).to_be_visible()
    for which, stored in (("entry", stored_entry), ("exit", stored_exit)):
        marker = page.locator(f'[title="{FIELD}: {which}"]')
        expect(marker).to_be_visible()
        settled(page)  # the farm's first view zooms in after a reload
        page.evaluate("(at) => fleet.map.setView(at, 18, { animate: false })", stored)
        mx, my = centre(marker)
        sx, sy = on_screen(page, *stored)
        assert abs(mx - sx) < 2 and abs(my - sy) < 2, f"the {which} marker is where it was saved"
    put_back = {k: field[k] for k in ("entry_lat", "entry_lon", "exit_lat", "exit_lon")}
    assert live.api().patch(f"/api/v1/fields/{field['id']}/", json=put_back).status_code == 200


def test_a_point_dropped_far_off_the_field_is_refused_and_said_so(open_page, live):
    live.reset()
    page = open_page("operator")
    field = open_field(page, live)
    sheet = page.locator("#draw-sheet")
    sheet.get_by_role("button", name="Set entry").click()
    page.evaluate("() => fleet.map.setZoom(fleet.map.getZoom() - 2, { animate: false })")
    yard = demo_farm.latlon(-60, 0)  # west of the yard, 100 m from the field
    page.mouse.click(*on_screen(page, *yard))
    sheet.get_by_role("button", name="Save changes").click()
    expect(sheet.get_by_role("alert")).to_have_text(
        "The entry point is too far from the field. "
        "Put it in the field or at most 20 m from its edge."
    )
    after = live.api("operator").get(f"/api/v1/fields/{field['id']}/").json()
    assert (after["entry_lat"], after["entry_lon"]) == (field["entry_lat"], field["entry_lon"])


def test_on_a_phone_set_entry_and_a_tap_reach_the_field_beside_the_sheet(open_page, live):
    live.reset()
    page = open_page("operator", viewport=PHONE)
    field = open_field(page, live)
    sheet = page.locator("#draw-sheet")
    for name in ("Set entry", "Set exit", "Save changes"):
        button = sheet.get_by_role("button", name=name)
        expect(button).to_be_in_viewport()
    # The field lies in the map above the sheet, where a finger can reach it.
    inside = demo_farm.latlon(100, -200)
    x, y = on_screen(page, *inside)
    assert 0 < x < PHONE["width"] and 0 < y < sheet.bounding_box()["y"]
    sheet.get_by_role("button", name="Set entry").tap()
    expect(sheet.locator("[data-placing]")).to_contain_text("Tap where vehicles drive into")
    page.touchscreen.tap(x, y)
    expect(sheet.locator("[data-placing]")).to_have_text("")
    sheet.get_by_role("button", name="Save changes").tap()
    expect(page.locator("#toast")).to_contain_text(f"Field {FIELD} saved")
    after = live.api("operator").get(f"/api/v1/fields/{field['id']}/").json()
    assert metres_between((after["entry_lat"], after["entry_lon"]), inside) < 3
    put_back = {"entry_lat": field["entry_lat"], "entry_lon": field["entry_lon"]}
    assert live.api().patch(f"/api/v1/fields/{field['id']}/", json=put_back).status_code == 200
