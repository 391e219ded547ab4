"""A real fleet server (python -m fleet.server) and one Chromium for the whole browser session.

The server is the integration suite's FleetServer (tests/integration/conftest.py)
on its own SQLite copy of the seeded demo farm, plus what these tests need: a
viewer and an operator of Apelsvoll, a route to follow, and a second farm (Nordgard) whose
robot reports right beside Apelsvoll's vehicles but must never appear on its map.
Map tiles point at a closed local port: the page must work with no tiles at all,
as it must in a field with no network.

Chromium is Debian's (/usr/bin/chromium); without it the tests skip and say so.
A failed test leaves a screenshot under test-artifacts/.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import expect

from tests.integration.conftest import FleetServer, manage, seeded_template  # noqa: F401

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
# An expectation holds as soon as the page shows it; the bound only says when to give
# up, and on a busy CI machine a menu took more than playwright's 5 s to fill in.
expect.set_options(timeout=15_000)
PASSWORDS = {
    "farmer": "apelsvoll",
    "viewer": "viewer-pass-123",
    "operator": "operator-pass-123",
    "outsider": "outsider-pass-123",
}
DESKTOP = {"width": 1280, "height": 800}
PHONE = {"width": 360, "height": 740}

# Beside the demo yard (60.8707 N, 10.6108 E), inside the field Storåker.
YARD = (60.8707, 10.6108)
# Where report_all puts the demo farm's vehicles (near where the demo does).
PLACED = {
    "Alsvinn": (YARD[0] + 0.00018, YARD[1] + 0.0011),
    "Arvaker": (YARD[0] + 0.00054, YARD[1] + 0.0015),
    "ACS": (YARD[0], YARD[1] + 0.00018),
}
ROUTE = [(60.87065, 10.61175), (60.87065, 10.61400), (60.87040, 10.61400), (60.87040, 10.61175)]

EXTRAS = """
import json, sys
from django.contrib.auth import get_user_model
from fleet.models import Farm, Membership, Role
from tasks.models import Route
from vehicles.models import Vehicle, VehicleKey
users = get_user_model().objects
apelsvoll = Farm.objects.get(slug="apelsvoll")
viewer = users.create_user("viewer", password="viewer-pass-123")
Membership.objects.create(user=viewer, farm=apelsvoll, role=Role.VIEWER)
operator = users.create_user("operator", password="operator-pass-123")
Membership.objects.create(user=operator, farm=apelsvoll, role=Role.OPERATOR)
outsider = users.create_user("outsider", password="outsider-pass-123")
nordgard = Farm.objects.create(name="Nordgard", slug="nordgard", lat=60.8707, lon=10.6108)
Membership.objects.create(user=outsider, farm=nordgard, role=Role.OWNER)
robbie = Vehicle.objects.create(farm=nordgard, name="Robbie", kind="robot_tractor")
Route.objects.create(farm=apelsvoll, name="Row 1", points=json.loads(sys.argv[-1]),
                     length_m=300.0)
Route.objects.create(farm=apelsvoll, name="Old headland", points=json.loads(sys.argv[-1]),
                     length_m=300.0)
# Sessions made here, not by logging in: password hashing is slow on purpose and
# would cost seconds per user; the login page itself has its own test.
from django.contrib.auth import BACKEND_SESSION_KEY, HASH_SESSION_KEY, SESSION_KEY
from django.contrib.sessions.backends.db import SessionStore
sessions = {}
for user in (users.get(username="farmer"), viewer, operator, outsider):
    session = SessionStore()
    session.update({SESSION_KEY: str(user.pk), HASH_SESSION_KEY: user.get_session_auth_hash(),
                    BACKEND_SESSION_KEY: "django.contrib.auth.backends.ModelBackend"})
    session.create()
    sessions[user.username] = session.session_key
print(json.dumps({"keys": {"Robbie": VehicleKey.issue(robbie)[1]}, "sessions": sessions}))
"""


def now_iso() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


class Agent:
    """A vehicle speaking the agent protocol by hand: one report per call."""

    def __init__(self, url: str, key: str) -> None:
        self.client = httpx.Client(
            base_url=url, timeout=10.0, headers={"Authorization": f"Bearer {key}"}
        )
        self.boot_id = uuid.uuid4().hex[:16]
        self.seq = 0
        self.last: dict = {}
        self.last_sample: dict = {}

    def report(
        self,
        lat: float,
        lon: float,
        heading: float = 90.0,
        speed: float = 0.0,
        battery: float = 80.0,
        state: str = "idle",
        task_status: list | None = None,
        extras: dict | None = None,
    ) -> dict:
        self.seq += 1
        self.last_sample = {
            "lat": lat,
            "lon": lon,
            "heading": heading,
            "speed": speed,
            "battery": battery,
            "state": state,
        }
        sample = {"seq": self.seq, "t": now_iso(), **self.last_sample}
        if extras:
            sample["extras"] = extras
        answer = self.client.post(
            "/api/agent/v1/report",
            json={"boot_id": self.boot_id, "samples": [sample], "task_status": task_status or []},
        )
        answer.raise_for_status()
        self.last = answer.json()
        return self.last


class BrowserServer:
    def __init__(self, server: FleetServer, keys: dict[str, str], sessions: dict[str, str]) -> None:
        self.server = server
        self.sessions = sessions
        self.url = server.url
        self.keys = keys
        self.agents = {name: Agent(server.url, key) for name, key in keys.items()}
        self.clients: dict[str, httpx.Client] = {}

    def report_all(self) -> None:
        """Every vehicle reports near where the demo puts it, so all are online and placed."""
        lat, lon = YARD
        self.agents["Alsvinn"].report(*PLACED["Alsvinn"], battery=81)
        self.agents["Arvaker"].report(*PLACED["Arvaker"], battery=64, state="driving")
        self.agents["ACS"].report(*PLACED["ACS"], heading=0, battery=100, state="at_wall")
        # Farm B's robot works right beside Apelsvoll: it must still never show there.
        self.agents["Robbie"].report(lat + 0.0003, lon + 0.0008)

    def reset(self) -> None:
        """Lift every Stop and close every open task, so each test starts from a calm farm.

        Straight SQL on the server's database: test set-up only, never how the product
        changes a task (that is tasks.services and the task state machine).
        """
        with sqlite3.connect(self.server.db_path, timeout=10) as db:
            db.execute("UPDATE vehicles_vehicle SET stop_requested = 0")
            db.execute(
                "UPDATE tasks_task SET state = 'cancelled' "
                "WHERE state IN ('queued', 'sent', 'running')"
            )
        self.report_all()

    def vehicle(self, name: str) -> dict:
        client = self.api()
        vehicles = client.get("/api/v1/vehicles/", params={"farm": "apelsvoll"}).json()
        return next(v for v in vehicles["results"] if v["name"] == name)

    def share_session(self, user: str, cookies: list[dict]) -> None:
        """An API client on the browser's session, with the CSRF header the API wants."""
        if user in self.clients:
            return
        client = httpx.Client(base_url=self.url, timeout=10.0)
        for cookie in cookies:
            client.cookies.set(cookie["name"], cookie["value"])
        client.get("/login/")  # any page with a form hands out the CSRF cookie
        client.headers["X-CSRFToken"] = client.cookies.get("csrftoken", "")
        self.clients[user] = client

    def api(self, user: str = "farmer") -> httpx.Client:
        """The farmer API as `user`, on the session made at set-up."""
        if user not in self.clients:
            self.share_session(user, [{"name": "sessionid", "value": self.sessions[user]}])
        return self.clients[user]


@pytest.fixture(scope="session")
def chromium_path() -> Path:
    if not CHROMIUM.exists():
        pytest.skip(f"browser tests need Debian's Chromium at {CHROMIUM} (apt install chromium)")
    return CHROMIUM


@pytest.fixture(scope="session")
def live(chromium_path, seeded_template, tmp_path_factory) -> Iterator[BrowserServer]:  # noqa: F811
    template, keys = seeded_template
    workdir = tmp_path_factory.mktemp("browser-server")
    db_path = workdir / "db.sqlite3"
    shutil.copy(template, db_path)
    saved = {
        name: os.environ.get(name)
        for name in ("MAP_STREET_TILES", "MAP_AERIAL_TILES", "FLEET_VAR_DIR")
    }
    # No tiles: a closed local port fails at once, as a field with no network would.
    os.environ.update(
        {
            "MAP_STREET_TILES": "http://127.0.0.1:9/{z}/{x}/{y}.png",
            "MAP_AERIAL_TILES": "http://127.0.0.1:9/a/{z}/{x}/{y}.png",
            "FLEET_VAR_DIR": str(workdir),
        }
    )
    try:
        out = manage(
            db_path, "shell", "-c", EXTRAS.replace("sys.argv[-1]", repr(json.dumps(ROUTE)))
        )
        made = json.loads(out.strip().splitlines()[-1])
        keys = {**keys, **made["keys"]}
        server = FleetServer(db_path=db_path, keys=keys, workdir=workdir)
        server.start()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    live = BrowserServer(server, keys, made["sessions"])
    live.report_all()
    yield live
    server.stop()


@pytest.fixture(scope="session")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(chromium_path), args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def sessions(live):
    """session(user): a logged-in browser state (the session cookie made at set-up)."""

    def session(user: str) -> dict:
        cookie = {
            "name": "sessionid",
            "value": live.sessions[user],
            "domain": "127.0.0.1",
            "path": "/",
            "expires": -1,
            "httpOnly": True,
            "secure": False,
            "sameSite": "Lax",
        }
        live.share_session(user, [cookie])
        return {"cookies": [cookie], "origins": []}

    return session


def drawn_where_placed(page, name: str) -> None:
    """Wait until the map draws the vehicle where report_all put it: a report is answered
    once it is stored, and its live message reaches the page a moment later."""
    from playwright.sync_api import expect

    marker = page.locator(f'.vehicle[data-name="{name}"]')
    expect(marker).to_have_attribute("data-lat", str(PLACED[name][0]))


def live_and_fresh(page, live) -> None:
    """Wait for the page's live link, then have every vehicle report again.

    On a busy machine a page can take seconds to open; reports sent before that
    may already be older than OFFLINE_AFTER when the map first draws them.
    """
    from playwright.sync_api import expect

    expect(page.locator("#link-dot")).to_have_attribute("data-state", "live")
    live.report_all()


def log_in(page, url: str, user: str) -> None:
    page.goto(url + "/login/")
    page.get_by_label("User name").fill(user)
    page.get_by_label("Password").fill(PASSWORDS[user])
    page.get_by_role("button", name="Log in").click()
    page.wait_for_url(lambda address: "/login/" not in address)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == "call":
        item.failed_call = report.failed


@pytest.fixture
def open_page(request, browser, sessions, live):
    """open_page(user, viewport, path): a fresh context logged in as `user`."""
    contexts = []

    def opener(user: str = "farmer", viewport: dict | None = None, path: str | None = None):
        context = browser.new_context(
            viewport=viewport or DESKTOP,
            storage_state=sessions(user),
            has_touch=viewport == PHONE,
            is_mobile=viewport == PHONE,
        )
        contexts.append(context)
        page = context.new_page()
        # Waits end when the page is ready; the bound only says when to give up, and a
        # busy CI machine needed more than 5 s for a sheet's button to show.
        page.set_default_timeout(15000)
        page.goto(live.url + (path or "/farms/apelsvoll/"))
        return page

    yield opener
    if getattr(request.node, "failed_call", False):
        ARTIFACTS.mkdir(exist_ok=True)
        for index, context in enumerate(contexts):
            for number, page in enumerate(context.pages):
                page.screenshot(path=str(ARTIFACTS / f"{request.node.name}-{index}-{number}.png"))
    for context in contexts:
        context.close()
