"""The worked swaths grow on the live map, and the work log page lists what was done,
with its filters, CSV and exports; a field's page shows its day."""

import uuid
from datetime import UTC, datetime, timedelta

import httpx
import pytest
from playwright.sync_api import expect

from agents import demo_farm

pytestmark = pytest.mark.browser


def iso(moment: datetime) -> str:
    return moment.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def work_a_row(live, north_m: float, ago_s: float = 30.0) -> None:
    """Alsvinn reports a 60 m row of Storåker with its implement working (24 s of it, in
    one batch, as a robot does after a short loss of link), and the periodic job runs."""
    start = datetime.now(UTC) - timedelta(seconds=ago_s)
    samples = []
    for n in range(121):
        lat, lon = demo_farm.latlon(60.0 + n * 0.5, north_m)
        samples.append(
            {
                "seq": n,
                "t": iso(start + timedelta(seconds=n * 0.2)),
                "lat": lat,
                "lon": lon,
                "heading": 90.0,
                "speed": 2.5,
                "battery": 80.0 - n * 0.01,
                "state": "following_waypoints",
                "extras": {"working": True},
            }
        )
    answer = httpx.post(
        live.url + "/api/agent/v1/report",
        headers={"Authorization": f"Bearer {live.keys['Alsvinn']}"},
        json={"boot_id": uuid.uuid4().hex[:16], "samples": samples, "task_status": []},
        timeout=10,
    )
    answer.raise_for_status()
    # The samples end seconds ago: older than the second the job leaves for its next run.
    live.server.manage("run_jobs", "--once")


def test_the_swath_layer_grows_while_a_vehicle_works(open_page, live):
    live.reset()
    page = open_page()
    expect(page.locator("body")).to_have_attribute("data-swaths", "0", timeout=10_000)
    work_a_row(live, -20.0, ago_s=60.0)
    # The map asks for what is new every few seconds and draws it.
    expect(page.locator(".swaths path")).not_to_have_count(0, timeout=10_000)
    drawn = int(page.locator("body").get_attribute("data-swaths"))
    work_a_row(live, -40.0)
    expect(page.locator("body")).not_to_have_attribute("data-swaths", str(drawn), timeout=10_000)
    assert page.locator(".swaths path").count() > drawn - 1
    live.reset()


def test_the_work_log_lists_the_record_with_filters_and_exports(open_page, live):
    live.reset()
    work_a_row(live, 0.0)
    page = open_page(path="/farms/apelsvoll/work/")
    row = page.locator("#work-records tr[data-kind='day']").filter(has_text="Alsvinn").first
    expect(row).to_contain_text("Storåker")
    assert float(row.locator("td.worked").inner_text()) > 0
    isoxml = row.get_by_role("link", name="ISOXML").get_attribute("href")
    assert isoxml.endswith("/export?format=isoxml")
    assert page.request.get(live.url + isoxml).status == 200
    # Another machine: none of Alsvinn's (the tractor may have worked in other tests).
    page.get_by_label("Machine").select_option(label="Arvaker")
    page.get_by_role("button", name="Show").click()
    expect(page.locator("#work-records tr[data-kind]").filter(has_text="Alsvinn")).to_have_count(0)
    expect(page.get_by_label("Machine")).to_have_value(str(live.vehicle("Arvaker")["id"]))
    csv_link = page.get_by_role("link", name="Download CSV").get_attribute("href")
    assert "format=csv" in csv_link and "vehicle=" in csv_link
    # The field's page for the day: the totals and the swaths on its map.
    page.get_by_label("Machine").select_option(label="Alsvinn")
    page.get_by_role("button", name="Show").click()
    page.locator("#work-records tr[data-kind='day'] td a").first.click()
    expect(page.locator("#field-totals")).to_contain_text("% of the field covered")
    assert float(page.locator("#field-totals").get_attribute("data-covered")) > 0
    expect(page.locator(".swaths path")).not_to_have_count(0, timeout=10_000)
    live.reset()
