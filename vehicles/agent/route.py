"""Lean ASGI routes for the agents' reports and doorbell, in front of Django.

The same checks and answers as the Django view (vehicles.agent.views.answer_report),
without Django's request machinery: under ASGI each of the project's middleware
hops to a thread and back for every request, which cost more than the report
itself (BENCHMARKS.md). A vehicle's report needs none of it: no session, no
CSRF (a bearer key), no templates. Everything else goes to Django unchanged.
"""

import asyncio

import orjson
from django.conf import settings

from agents.protocol import REPORT_PATH, WAIT_PATH
from vehicles.agent.views import answer_report, answer_wait, bearer_secret

JSON_HEADERS = [(b"content-type", b"application/json")]
TOO_LARGE = b'{"error": "the request is too large"}'
WAIT_BODY_LIMIT = 1024  # {"revision": N}


def with_fast_reports(django_app):
    async def app(scope, receive, send):
        route = scope["path"] if scope["type"] == "http" and scope["method"] == "POST" else ""
        if route == REPORT_PATH:
            await _report(scope, receive, send)
        elif route == WAIT_PATH:
            # Served only here: a request that waits 20 s must hold no thread, and
            # Django's synchronous middleware would hold one.
            await _wait(scope, receive, send)
        else:
            await django_app(scope, receive, send)

    return app


async def _report(scope, receive, send) -> None:
    body = await _body(receive, settings.DATA_UPLOAD_MAX_MEMORY_SIZE)
    if body is None:
        await _answer(send, 413, TOO_LARGE)
        return
    await _reply(send, *await answer_report(_bearer(scope), body, _header(scope, b"content-type")))


async def _wait(scope, receive, send) -> None:
    """The doorbell; an agent that hangs up ends its wait at once, not in 20 s."""
    body = await _body(receive, WAIT_BODY_LIMIT)
    if body is None:
        await _answer(send, 413, TOO_LARGE)
        return
    gone = asyncio.ensure_future(_hung_up(receive))
    try:
        status, answer = await answer_wait(
            _bearer(scope), body, gone, _header(scope, b"content-type")
        )
    finally:
        gone.cancel()
    await _reply(send, status, answer)


async def _hung_up(receive) -> None:
    while (await receive())["type"] != "http.disconnect":
        pass


async def _reply(send, status: int, answer: dict) -> None:
    headers = JSON_HEADERS + ([(b"www-authenticate", b"Bearer")] if status == 401 else [])
    await _answer(send, status, orjson.dumps(answer), headers)


async def _body(receive, limit: int) -> bytes | None:
    chunks, size = [], 0
    while True:
        message = await receive()
        if message["type"] == "http.disconnect":
            return b""
        chunk = message.get("body", b"")
        size += len(chunk)
        if size > limit:
            return None
        chunks.append(chunk)
        if not message.get("more_body"):
            return b"".join(chunks)


def _bearer(scope) -> str | None:
    authorization = _header(scope, b"authorization")
    return bearer_secret(authorization) if authorization is not None else None


def _header(scope, wanted: bytes) -> str | None:
    for name, value in scope.get("headers", []):
        if name == wanted:
            return value.decode("latin-1")
    return None


async def _answer(send, status: int, body: bytes, headers=JSON_HEADERS) -> None:
    headers = [*headers, (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
