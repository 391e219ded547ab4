"""Every page in English and in Norwegian Bokmål, on a phone, a tablet and a desk.

One page load per case: it is in the browser's language, nothing runs off the side
of the screen, and the console stays clean. Then the picker: a farmer who picks a
language keeps it on the next page, whatever the browser asks for.
"""

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import ARTIFACTS, DESKTOP, PHONE, YARD, live_and_fresh

pytestmark = pytest.mark.browser

TABLET = {"width": 768, "height": 1024}
VIEWPORTS = {"phone": PHONE, "tablet": TABLET, "desktop": DESKTOP}
# A word each page shows in each language (the top bar's Stop all, or the page's own).
LANGUAGES = {
    "en": {"locale": "en-GB", "farm": "Stop all", "login": "Log in", "cab": "Map"},
    "nb": {"locale": "nb-NO", "farm": "Stopp alle", "login": "Logg inn", "cab": "Kart"},
}
PAGES = {
    "dashboard": ("/farms/apelsvoll/", "farm"),
    "fleet": ("/farms/apelsvoll/fleet/", "farm"),
    "upload": ("/farms/apelsvoll/upload/", "farm"),
    "sessions": ("/farms/apelsvoll/analysis/", "farm"),
    "work": ("/farms/apelsvoll/work/", "farm"),
    "cab": ("/cab/{tractor}/", "cab"),
    "login": ("/login/", "login"),
}
NO_TILES = "http://127.0.0.1:9/"  # the closed port the map tiles point at (conftest)


def open_in(browser, sessions, live, language: str, viewport: dict, path: str, user="farmer"):
    context = browser.new_context(
        viewport=viewport,
        locale=LANGUAGES[language]["locale"],
        storage_state=sessions(user) if user else None,
        has_touch=viewport == PHONE,
        is_mobile=viewport == PHONE,
    )
    page = context.new_page()
    page.set_default_timeout(8000)
    problems: list[str] = []
    page.on("pageerror", lambda error: problems.append(str(error)))
    page.on(
        "console",
        lambda message: (
            message.type == "error"
            and not message.location.get("url", "").startswith(NO_TILES)
            and problems.append(f"{message.text} {message.location.get('url')}")
        ),
    )
    page.goto(live.url + path)
    return context, page, problems


@pytest.mark.parametrize("viewport", VIEWPORTS, ids=list(VIEWPORTS))
@pytest.mark.parametrize("language", LANGUAGES)
@pytest.mark.parametrize("name", PAGES)
def test_every_page_reads_in_the_browsers_language_and_fits(
    browser, sessions, live, name, language, viewport
):
    path, word = PAGES[name]
    path = path.format(tractor=live.vehicle("Arvaker")["id"])
    user = None if name == "login" else "farmer"
    size = VIEWPORTS[viewport]
    context, page, problems = open_in(browser, sessions, live, language, size, path, user)
    try:
        # The first page a server process renders in a language can be slow here.
        expect(page.locator("html")).to_have_attribute("lang", language, timeout=15_000)
        expect(page.get_by_text(LANGUAGES[language][word], exact=True).first).to_be_attached()
        if name == "dashboard":
            link = page.locator("#link-dot")
            expect(link).to_have_attribute("data-state", "live", timeout=15_000)
            live_and_fresh(page, live)
            expect(page.locator(".vehicle-chip").first).to_be_visible()
        page.wait_for_load_state("networkidle")
        wide = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
        assert wide <= 0, f"{name} runs {wide} px off the side"
        assert not problems, problems
    except Exception:
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"language-{name}-{language}-{viewport}.png"))
        raise
    finally:
        context.close()


def test_events_and_a_robots_words_read_in_norwegian_live(browser, sessions, live):
    """Written when a vehicle reports or a farmer taps Stop, read in the reader's language:
    events already there when the map opens, and one that arrives live."""
    live.reset()
    lat, lon = YARD
    robot = live.agents["Alsvinn"]
    robot.report(lat + 0.00018, lon + 0.0011, battery=12)  # battery low: an event
    context, page, problems = open_in(browser, sessions, live, "nb", DESKTOP, "/farms/apelsvoll/")
    try:
        live_and_fresh(page, live)
        page.get_by_role("button", name="Hendelser").first.click()
        panel = page.locator("#events-panel")
        expect(panel).to_contain_text("Alsvinn har 12 % batteri")
        alsvinn = live.vehicle("Alsvinn")["id"]
        live.api().post("/api/v1/tasks/", json={"vehicle": alsvinn, "kind": "stop"})
        expect(panel).to_contain_text("Stopp fra farmer")
        # What the robot says of itself, in the Tasks panel's line under the vehicle.
        robot.report(lat + 0.00018, lon + 0.0011, extras={"waiting": "waiting: no RTK fix"})
        page.get_by_role("button", name="Oppdrag").first.click()
        expect(page.locator("#tasks-panel")).to_contain_text("Venter: ingen RTK-fiks")
        assert not problems, problems
    finally:
        context.close()
        live.reset()


def test_the_picked_language_is_kept_whatever_the_browser_asks(browser, sessions, live):
    context, page, _ = open_in(browser, sessions, live, "en", DESKTOP, "/farms/apelsvoll/fleet/")
    try:
        page.get_by_label("Language").select_option("nb")
        expect(page.locator("html")).to_have_attribute("lang", "nb")
        expect(page.locator("#vehicles-title")).to_contain_text("Kjøretøy")
        page.goto(live.url + "/farms/apelsvoll/")
        expect(page.locator("html")).to_have_attribute("lang", "nb")
        expect(page.get_by_role("button", name="Stopp alle")).to_be_visible()
        page.get_by_label("Språk").select_option("en")
        expect(page.get_by_role("button", name="Stop all")).to_be_visible()
    finally:
        context.close()


def test_norwegian_figures_have_a_decimal_comma_and_speeds_are_in_kmh(browser, sessions, live):
    live.reset()
    context, page, _ = open_in(browser, sessions, live, "nb", DESKTOP, "/farms/apelsvoll/fleet/")
    try:
        row = page.locator('#vehicles tr:has-text("Alsvinn")')
        # The robot's limit is 2.5 m/s: 9,0 km/h to a Norwegian farmer.
        expect(row.locator("td.limit")).to_have_text("9,0 km/h")
        expect(page.locator("#fields tbody")).to_contain_text(" ha")
        assert "." not in page.locator("#fields tbody td").nth(1).inner_text()
    finally:
        context.close()
