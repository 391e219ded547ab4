"""The upload page in a real Chromium: progress, a preview on the map, Save, and errors."""

from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import ARTIFACTS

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


@pytest.mark.parametrize(
    ("language", "said"),
    [
        ("en", "row 3: latitude 91.2 is out of range (-90..90)"),
        ("nb", "rad 3: breddegrad 91.2 er utenfor gyldig område (-90..90)"),
    ],
)
def test_a_bad_file_shows_its_place_in_the_pages_language_and_cannot_be_saved(
    open_page, live, language, said
):
    page = open_page("farmer", path=UPLOAD)
    # The cookie the page's language switch sets; the upload's answer follows it.
    page.context.add_cookies([{"name": "fleet_language", "value": language, "url": live.url}])
    page.reload()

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

    expect(page.locator("#upload-error")).to_have_text(said)
    expect(page.locator("#upload-save")).to_be_disabled()


def test_a_field_boundary_preview_shows_its_area(open_page):
    page = open_page("farmer", path=UPLOAD)
    page.select_option("#upload-kind", "field")

    page.set_input_files("#upload-file", str(FILES / "field_hole.geojson"))

    expect(page.locator("#upload-status")).to_contain_text("6.0 ha")


def test_a_viewer_sees_the_preview_but_cannot_save(open_page):
    page = open_page("viewer", path=UPLOAD)

    page.set_input_files("#upload-file", str(FILES / "route.gpx"))

    expect(page.locator("#upload-error")).to_contain_text("viewer of this farm and cannot upload")
    expect(page.locator("#upload-save")).to_be_disabled()


def _teigar_kml() -> bytes:
    """Three named fields of a whole-farm export, inside Apelsvoll's fence."""
    lat0, lon0 = 60.8707, 10.6108
    north, east = 1 / 111_320, 1 / 54_200  # degrees per metre at 60.87 N

    def square(x: float, y: float) -> str:
        corners = [(x, y), (x + 60, y), (x + 60, y + 60), (x, y + 60), (x, y)]
        return " ".join(f"{lon0 + cx * east:.7f},{lat0 + cy * north:.7f}" for cx, cy in corners)

    placemarks = "".join(
        f"<Placemark><name>{name}</name><Polygon><outerBoundaryIs><LinearRing><coordinates>"
        f"{square(x, y)}</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
        for name, x, y in (
            ("Nordre teig", 200, -150),
            ("Søndre teig", 200, -300),
            ("Myra", 100, -300),
        )
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2">'
        f"<Document>{placemarks}</Document></kml>"
    ).encode()


def test_a_file_of_several_fields_shows_each_with_a_tick_box_and_saves_the_ticked(open_page, live):
    page = open_page("farmer", path=UPLOAD)
    page.select_option("#upload-kind", "field")

    page.set_input_files(
        "#upload-file",
        files=[{"name": "teigar.kml", "mimeType": "application/xml", "buffer": _teigar_kml()}],
    )

    boxes = page.locator("#upload-field-list input[type=checkbox]")
    expect(boxes).to_have_count(3)
    expect(page.locator("#upload-status")).to_contain_text("3 fields")
    fields_drawn = page.locator('#upload-map .leaflet-overlay-pane path[stroke="#2e7d32"]')
    expect(fields_drawn).to_have_count(3)
    expect(page.locator("#upload-name")).to_be_disabled()
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "upload-several-fields.png"))
    page.get_by_label("Myra · 0.36 ha").uncheck()
    page.click("#upload-save")

    expect(page.locator("#upload-status")).to_have_text(
        "Saved 2 fields: “Nordre teig”, “Søndre teig”."
    )
    fields = live.api().get("/api/v1/fields/", params={"farm": "apelsvoll"}).json()["results"]
    names = {f["name"] for f in fields}
    assert {"Nordre teig", "Søndre teig"} <= names and "Myra" not in names
