"""The upload page in a real Chromium: progress, a preview on the map, Save, and errors."""

from pathlib import Path

import pytest
from playwright.sync_api import expect

pytestmark = pytest.mark.browser

FILES = Path(__file__).resolve().parents[1] / "tasks" / "files"
UPLOAD = "/farms/apelsvoll/upload/"


def test_a_farmer_previews_a_kmz_on_the_map_and_saves_it(open_page):
    page = open_page("farmer", path=UPLOAD)
    page.fill("#upload-name", "Road from the browser")

    page.set_input_files("#upload-file", str(FILES / "route.kmz"))

    expect(page.locator("#upload-status")).to_contain_text("4 waypoints")
    expect(page.locator("#upload-status")).to_contain_text("read as kmz")
    expect(page.locator("#upload-progress")).to_have_attribute("value", "1")
    expect(page.locator("#upload-map .leaflet-overlay-pane path").first).to_be_visible()
    page.click("#upload-save")
    expect(page.locator("#upload-status")).to_have_text("Saved as “Road from the browser”.")


def test_a_bad_file_shows_its_place_and_cannot_be_saved(open_page):
    page = open_page("farmer", path=UPLOAD)

    page.set_input_files(
        "#upload-file",
        files=[
            {
                "name": "rows.csv",
                "mimeType": "text/csv",
                "buffer": b"lat;lon\r\n60,8701;10,6101\r\n91,2;10,6104\r\n",
            }
        ],
    )

    expect(page.locator("#upload-error")).to_have_text(
        "row 3: latitude 91.2 is out of range (-90..90)"
    )
    expect(page.locator("#upload-save")).to_be_disabled()


def test_a_field_boundary_preview_shows_its_area(open_page):
    page = open_page("farmer", path=UPLOAD)
    page.select_option("#upload-kind", "field")

    page.set_input_files("#upload-file", str(FILES / "field_hole.geojson"))

    expect(page.locator("#upload-status")).to_contain_text("5.96 ha")


def test_a_viewer_sees_the_preview_but_cannot_save(open_page):
    page = open_page("viewer", path=UPLOAD)

    page.set_input_files("#upload-file", str(FILES / "route.gpx"))

    expect(page.locator("#upload-error")).to_contain_text("viewer of this farm and cannot upload")
    expect(page.locator("#upload-save")).to_be_disabled()
