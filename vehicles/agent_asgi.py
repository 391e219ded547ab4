"""A lean ASGI route for the agents' reports, in front of Django.

The same checks and answers as the Django view (vehicles.agent_api.answer_report),
without Django's request machinery: under ASGI each of the project's middleware
hops to a thread and back for every request, which cost more than the report
itself (BENCHMARKS.md). A vehicle's report needs none of it: no session, no
CSRF (a bearer key), no templates. Everything else goes to Django unchanged.
"""

import orjson
from django.conf import settings

from vehicles.agent_api import answer_report, answer_wait, bearer_secret

# The doorbell (vehicles/doorbell.py) is served only here: a request that waits
# 20 s must hold no thread, and Django's synchronous middleware would hold one.
ROUTES = {"/api/agent/v1/report": answer_report, "/api/agent/v1/wait": answer_wait}
JSON_HEADERS = [(b"content-type", b"application/json")]
WAIT_BODY_LIMIT = 1024


def with_fast_reports(django_app):
    async def app(scope, receive, send):
        answer = ROUTES.get(scope["path"]) if scope["type"] == "http" else None
        if answer is not None and scope["method"] == "POST":
            await _agent(answer, scope, receive, send)
        else:
            await django_app(scope, receive, send)

    return app


async def _agent(answer_for, scope, receive, send) -> None:
    limit = settings.DATA_UPLOAD_MAX_MEMORY_SIZE if answer_for is answer_report \
        else WAIT_BODY_LIMIT
    body = await _body(receive, limit)
    if body is None:
        await _answer(send, 413, b'{"error": "the request is too large"}')
        return
    status, answer = await answer_for(_bearer(scope), body)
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
    for name, value in scope.get("headers", []):
        if name == b"authorization":
            return bearer_secret(value.decode("latin-1"))
    return None


async def _answer(send, status: int, body: bytes, headers=JSON_HEADERS) -> None:
    headers = [*headers, (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
