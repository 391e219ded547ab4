"""The fleet page: routine management without the admin panel."""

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
    dialog.get_by_label("Speed limit (m/s)").fill("1.2")
    dialog.get_by_role("button", name="Save").click()
    row = page.get_by_role("row", name="Gullfaxi")
    expect(row).to_contain_text("1.2 m/s")

    row.get_by_role("button", name="Edit").click()
    dialog.get_by_label("Speed limit (m/s)").fill("99")
    dialog.get_by_role("button", name="Save").click()
    expect(dialog.get_by_role("alert")).to_contain_text("between 0 and 15")
    dialog.get_by_label("Speed limit (m/s)").fill("1.5")
    dialog.get_by_role("button", name="Save").click()
    expect(row).to_contain_text("1.5 m/s")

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
