"""The body limit in front of everything: a route's limit, 413 before the body is read.

Driven through the ASGI layer with a recording app behind it: what matters here is
what the layer lets through and what it answers. The real server with a 400 MB
body is tests/integration/test_hostile_body.py.
"""

import asyncio
import concurrent.futures
import functools
import json

import pytest
from django.conf import settings

from fleet.body_limit import BodyLimit, limit_for

MB = 1024 * 1024


@pytest.mark.parametrize(
    "path, setting",
    [
        ("/login/", "PAGE_BODY_MAX_BYTES"),
        ("/farms/apelsvoll/", "PAGE_BODY_MAX_BYTES"),
        ("/no/such/path", "PAGE_BODY_MAX_BYTES"),
        ("/api/v1/tasks/", "API_BODY_MAX_BYTES"),
        ("/admin/login/", "API_BODY_MAX_BYTES"),
        ("/api/v1/farms/apelsvoll/routes/upload", "UPLOAD_BODY_MAX_BYTES"),
        ("/api/v1/farms/apelsvoll/fields/upload", "UPLOAD_BODY_MAX_BYTES"),
        ("/api/agent/v1/report", "AGENT_REPORT_MAX_BYTES"),
        ("/api/agent/v1/camera", "CAMERA_MAX_BYTES"),
        ("/api/agent/v1/wait", "PAGE_BODY_MAX_BYTES"),
    ],
)
def test_each_route_has_its_limit(path, setting):
    assert limit_for(path)[0] == getattr(settings, setting)


def test_the_limits_are_small_for_pages_and_fit_what_each_route_takes():
    assert settings.PAGE_BODY_MAX_BYTES <= 64 * 1024
    assert settings.UPLOAD_BODY_MAX_BYTES > settings.UPLOAD_MAX_BYTES
    assert settings.AGENT_REPORT_MAX_BYTES < settings.UPLOAD_BODY_MAX_BYTES


def test_the_largest_valid_report_fits_under_the_agent_limit():
    """A full report, each sample with the most extras the server takes, is never a 413."""
    from vehicles.agent.validate import EXTRAS_MAX_BYTES

    sample = {
        "seq": 2**63 - 1,
        "t": "2026-12-18T04:42:51.123+00:00",
        "lat": -89.12345678,
        "lon": -179.12345678,
        "heading": 359.99,
        "speed": 12.345,
        "battery": 100.0,
        "state": "x" * 32,
        "extras": {"pad": "x" * (EXTRAS_MAX_BYTES - 12)},
    }
    report = {
        "boot_id": "b" * 64,
        "samples": [sample] * settings.MAX_SAMPLES_PER_REPORT,
        "task_status": [],
    }
    assert len(json.dumps(report).encode()) < settings.AGENT_REPORT_MAX_BYTES


class Recorder:
    """The app behind the layer: reads the whole body, answers 200, remembers what it saw."""

    def __init__(self) -> None:
        self.called = False
        self.body = b""
        self.disconnected = False

    async def __call__(self, scope, receive, send) -> None:
        self.called = True
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                self.disconnected = True
                return
            self.body += message.get("body", b"")
            if not message.get("more_body"):
                break
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})


class Client:
    """An HTTP request in ASGI messages: the body in chunks, counted as the layer takes them."""

    def __init__(self, chunks: list[bytes]) -> None:
        self.chunks = chunks
        self.taken = 0
        self.sent: list[dict] = []

    async def receive(self) -> dict:
        if self.taken == len(self.chunks):
            return {"type": "http.disconnect"}
        self.taken += 1
        more = self.taken < len(self.chunks)
        return {"type": "http.request", "body": self.chunks[self.taken - 1], "more_body": more}

    async def send(self, message: dict) -> None:
        self.sent.append(message)

    @property
    def status(self) -> int:
        return next(m["status"] for m in self.sent if m["type"] == "http.response.start")

    @property
    def answer(self) -> dict:
        return json.loads(b"".join(m.get("body", b"") for m in self.sent if "body" in m))


def in_own_loop(test):
    """The async test run by asyncio.run in a thread of its own: the browser tests'
    Playwright keeps an event loop running in the main thread for the rest of the session."""

    @functools.wraps(test)
    def run() -> None:
        with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
            pool.submit(asyncio.run, test()).result()

    return run


def scope(path: str, length: int | None) -> dict:
    headers = [(b"content-type", b"application/x-www-form-urlencoded")]
    if length is not None:
        headers.append((b"content-length", str(length).encode()))
    return {"type": "http", "method": "POST", "path": path, "headers": headers}


@in_own_loop
async def test_a_declared_length_over_the_limit_is_refused_unread():
    app, client = Recorder(), Client([b"x" * MB] * 400)
    await BodyLimit(app)(scope("/login/", 400 * MB), client.receive, client.send)
    assert client.status == 413 and not app.called and client.taken == 0
    assert client.answer["limit_bytes"] == settings.PAGE_BODY_MAX_BYTES
    assert "a page or the login form" in client.answer["error"]
    start = next(m for m in client.sent if m["type"] == "http.response.start")
    assert (b"connection", b"close") in start["headers"]


@in_own_loop
async def test_a_chunked_body_is_cut_off_just_past_the_limit():
    app, client = Recorder(), Client([b"x" * 16 * 1024] * 25_600)  # 400 MB without a length
    await BodyLimit(app)(scope("/login/", None), client.receive, client.send)
    assert client.status == 413 and app.disconnected
    assert client.taken == settings.PAGE_BODY_MAX_BYTES // (16 * 1024) + 1
    assert len(client.sent) == 2, "the app's own answer is dropped"


@in_own_loop
async def test_bodies_within_the_limit_reach_the_app_whole():
    upload = b"x" * (settings.UPLOAD_MAX_BYTES - 1)
    path = "/api/v1/farms/apelsvoll/routes/upload"
    for length in (len(upload), None):
        app, client = Recorder(), Client([upload[:MB], upload[MB:]])
        await BodyLimit(app)(scope(path, length), client.receive, client.send)
        assert client.status == 200 and app.body == upload


@in_own_loop
async def test_an_agent_report_over_its_limit_is_refused_and_names_it():
    app, client = Recorder(), Client([b"{}"])
    length = settings.AGENT_REPORT_MAX_BYTES + 1
    await BodyLimit(app)(scope("/api/agent/v1/report", length), client.receive, client.send)
    assert client.status == 413 and "an agent's report" in client.answer["error"]


@in_own_loop
async def test_websockets_pass_untouched():
    seen = []

    async def inner(scope, receive, send):
        seen.append(scope["type"])

    await BodyLimit(inner)({"type": "websocket", "path": "/ws/x/"}, None, None)
    assert seen == ["websocket"]
