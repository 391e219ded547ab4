"""The fleet page: routine management without the admin panel."""

import re

import pytest
from playwright.sync_api import expect

from tests.conftest import square

pytestmark = pytest.mark.browser
FLEET = "/farms/apelsvoll/fleet/"


def test_an_owner_adds_a_vehicle_edits_it_and_makes_and_revokes_its_key(open_page, live):
    live.reset()
    page = open_page(path=FLEET)
    expect(page.locator("#vehicles tr[data-vehicle]")).to_have_count(3)
    expect(page.get_by_role("row", name="Alsvinn")).to_contain_text("81 %")

    page.get_by_role("button", name="Add vehicle").click()
    dialog = page.locator("#vehicle-dialog")
    dialog.get_by_label("Name").fill("Gullfaxi")
    dialog.get_by_label("Kind").select_option("robot_tractor")
    dialog.get_by_label("Speed limit (km/h)").fill("4.3")
    dialog.get_by_role("button", name="Save").click()
    row = page.get_by_role("row", name="Gullfaxi")
    expect(row).to_contain_text("4.3 km/h")

    row.get_by_role("button", name="Edit").click()
    dialog.get_by_label("Speed limit (km/h)").fill("99")
    dialog.get_by_role("button", name="Save").click()
    expect(dialog.get_by_role("alert")).to_contain_text("at most 54 km/h")
    dialog.get_by_label("Speed limit (km/h)").fill("5.4")
    dialog.get_by_role("button", name="Save").click()
    expect(row).to_contain_text("5.4 km/h")

    row.get_by_role("button", name="Keys").click()
    keys = page.locator("#keys-dialog")
    expect(keys).to_contain_text("No keys yet")
    keys.get_by_role("button", name="Create key").click()
    secret = keys.locator("code.secret")
    expect(secret).to_contain_text("fk_")
    key = secret.inner_text()
    expect(keys.locator("code.command")).to_have_text(
        f"python -m agents run --server {live.url} --key {key} --kind robot"
    )
    agent_answer = live.agents["Alsvinn"].client.post(
        "/api/agent/v1/report",
        json={"boot_id": "gullfaxi-boot", "samples": []},
        headers={"Authorization": f"Bearer {key}"},
    )
    assert agent_answer.status_code == 200, "the key shown works for the new vehicle"

    keys.get_by_role("button", name="Revoke").click()
    expect(keys.locator("tr.revoked")).to_have_count(1)
    agent_answer = live.agents["Alsvinn"].client.post(
        "/api/agent/v1/report",
        json={"boot_id": "gullfaxi-boot", "samples": []},
        headers={"Authorization": f"Bearer {key}"},
    )
    assert agent_answer.status_code == 401, "a revoked key is refused"


def test_routes_and_fields_have_a_preview_and_can_be_deleted(open_page, live):
    live.reset()
    farmer = live.api()
    field = farmer.post(
        "/api/v1/fields/",
        json={
            "farm": "apelsvoll",
            "name": "Short-lived",
            "boundary": square(60.874, 10.62, 0.0005),
            "headland_m": 6,
        },
    ).json()
    page = open_page(path=FLEET)
    route_row = page.get_by_role("row", name="Old headland")
    route_row.get_by_role("button", name="Preview").click()
    expect(page.locator("#preview-map path.route-preview")).to_have_count(1)
    route_row.get_by_role("button", name="Delete").click()
    page.locator("#confirm-dialog").get_by_role("button", name="Delete").click()
    expect(route_row).to_have_count(0)

    field_row = page.locator(f'#fields tr[data-field="{field["id"]}"]')
    expect(field_row).to_contain_text("Short-lived")
    field_row.get_by_role("button", name="Delete").click()
    page.locator("#confirm-dialog").get_by_role("button", name="Delete").click()
    expect(field_row).to_have_count(0)
    names = [f["name"] for f in farmer.get("/api/v1/fields/").json()["results"]]
    assert "Short-lived" not in names


def test_a_viewer_reads_the_fleet_page_but_manages_nothing(open_page, live):
    page = open_page("viewer", path=FLEET)
    expect(page.locator("#vehicles tr[data-vehicle]")).not_to_have_count(0)
    expect(page.get_by_role("button", name="Add vehicle")).to_have_count(0)
    expect(page.get_by_role("button", name="Keys")).to_have_count(0)
    expect(page.get_by_role("button", name="Delete")).to_have_count(0)
    expect(page.get_by_role("button", name="Preview").first).to_be_visible()


def test_an_owner_deletes_a_vehicle_after_reading_what_goes_with_it(open_page, live):
    farmer = live.api()
    made = farmer.post(
        "/api/v1/vehicles/",
        json={"farm": "apelsvoll", "name": "Sleipner", "kind": "robot_tractor"},
    )
    assert made.status_code == 201, made.text
    page = open_page(path=FLEET)
    row = page.get_by_role("row", name="Sleipner")
    row.get_by_role("button", name="Delete").click()
    dialog = page.locator("#confirm-dialog")
    expect(dialog).to_contain_text("Delete Sleipner? Its keys")
    expect(dialog).to_contain_text("its task history go with it")
    dialog.get_by_role("button", name="Delete").click()
    expect(row).to_have_count(0)
    assert farmer.get(f"/api/v1/vehicles/{made.json()['id']}/").status_code == 404


def test_a_viewer_has_no_delete_for_vehicles(open_page, live):
    page = open_page("viewer", path=FLEET)
    expect(page.locator("#vehicles tr[data-vehicle]")).not_to_have_count(0)
    expect(page.locator("[data-delete-vehicle]")).to_have_count(0)


def test_a_vehicles_day_is_shown_on_the_map_and_taken_away_as_files(open_page, live):
    live.reset()
    for step in range(5):  # Alsvinn drives a little today
        live.agents["Alsvinn"].report(60.8709, 10.6115 + step * 0.0002, speed=1.5)
    page = open_page(path=FLEET)
    form = page.locator("#track-form")
    form.get_by_label("Vehicle").select_option(label="Alsvinn")
    form.get_by_role("button", name="Show on the map").click()
    expect(page.locator("#track-summary")).to_contain_text("Alsvinn on ")
    expect(page.locator("#preview-map path.day-track")).to_have_count(1)
    for fmt, sign in (("gpx", "<gpx"), ("kml", "<kml"), ("geojson", "Feature"), ("csv", "lat")):
        link = page.locator(f'#track-exports a[data-format="{fmt}"]')
        expect(link).to_be_visible()
        answer = page.request.get(live.url + link.get_attribute("href"))
        assert answer.status == 200 and sign in answer.text(), fmt


def test_a_member_chooses_the_events_that_reach_them_by_email(open_page, live):
    url = "/api/v1/farms/apelsvoll/notifications"
    before = live.api().get(url).json()["email_kinds"]
    page = open_page(path=FLEET)
    card = page.locator("#alerts-card")
    for kind in ("Vehicle offline", "Battery low", "Task succeeded"):
        card.get_by_label(kind).uncheck()
    card.get_by_label("Vehicle offline").check()
    card.get_by_label("Battery low").check()
    card.get_by_role("button", name="Save my alerts").click()
    expect(card.get_by_role("status")).to_have_text("Saved.")
    chosen = live.api().get(url).json()["email_kinds"]
    assert {"offline", "battery_low"} <= set(chosen) and "task_succeeded" not in chosen
    page.reload()
    expect(page.locator("#alerts-card").get_by_label("Battery low")).to_be_checked()
    live.api().put(url, json={"email_kinds": before})


def test_a_field_is_planned_on_the_map_with_its_length_and_time_and_saved_as_a_route(
    open_page, live
):
    page = open_page(path=FLEET)
    row = page.locator("#fields tr[data-field]").first
    row.get_by_role("button", name="Plan coverage").click()
    card = page.locator("#coverage-card")
    expect(card.locator("h2")).to_contain_text("Plan coverage of ")
    card.get_by_label("Working width (m)").fill("6")
    card.get_by_label("Row direction in degrees (empty: the fewest turns)").fill("90")
    card.get_by_role("button", name="Show the plan").click()
    summary = card.locator(".coverage-summary")
    expect(summary).to_have_text(
        re.compile(r"^\d+ rows, [\d.]+ k?m, about [\dh min]+ at 9\.0 km/h; \d+ % of the field")
    )
    expect(page.locator("#preview-map path.coverage-plan")).to_have_count(1)
    card.get_by_label("Name of the route").fill("Rows at 6 m")
    card.get_by_role("button", name="Save as a route").click()
    expect(card.get_by_role("status").last).to_contain_text("Saved as the route Rows at 6 m")
    expect(page.get_by_role("row", name="Rows at 6 m")).to_be_visible()
    routes = live.api().get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
    saved = next(r for r in routes if r["name"] == "Rows at 6 m")
    live.api().delete(f"/api/v1/routes/{saved['id']}/")


def test_an_owner_sets_a_vehicles_implement_width(open_page, live):
    live.reset()
    page = open_page(path=FLEET)
    page.get_by_role("button", name="Add vehicle").click()
    dialog = page.locator("#vehicle-dialog")
    dialog.get_by_label("Name").fill("Skinfaxi")
    dialog.get_by_label("Kind").select_option("manned_tractor")
    dialog.get_by_label("Working width (m)").fill("0")
    dialog.get_by_role("button", name="Save").click()
    expect(dialog.get_by_role("alert")).to_contain_text("over 0 and at most 60")
    dialog.get_by_label("Implement (optional)").fill("seed drill")
    dialog.get_by_label("Working width (m)").fill("6")
    dialog.get_by_role("button", name="Save").click()
    expect(page.get_by_role("row", name="Skinfaxi")).to_be_visible()
    saved = live.vehicle("Skinfaxi")
    try:
        assert (saved["implement_width_m"], saved["implement_name"]) == (6.0, "seed drill")
    finally:
        live.api().delete(f"/api/v1/vehicles/{saved['id']}/")
