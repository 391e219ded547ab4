"""Request bodies refused by size before anything reads them: the outermost ASGI layer.

Each route has its limit (`limit_for`): a few kilobytes for the login form and
pages, the upload limit for file uploads, the agent limits for reports and camera
frames. A body that declares a larger Content-Length is answered 413 at once and
never read; a chunked body without a length is counted as it passes and cut off
at the limit. Either way the server holds at most one chunk of it, so a 400 MB
form POST costs no memory (docs/deployment.md has the measurement).

Django's own DATA_UPLOAD_MAX_MEMORY_SIZE stays behind this as a second line.
"""

import re

import orjson
from django.conf import settings

# (path pattern, setting that holds the limit, what the limit is for); first match wins.
ROUTES = [
    (re.compile(r"/api/agent/v1/report$"), "AGENT_REPORT_MAX_BYTES", "an agent's report"),
    (re.compile(r"/api/agent/v1/camera$"), "CAMERA_MAX_BYTES", "a camera frame"),
    (re.compile(r"/api/agent/v1/"), "PAGE_BODY_MAX_BYTES", "the agent API"),
    (
        re.compile(r"/api/v1/farms/[^/]+/(routes|fields)/upload$"),
        "UPLOAD_BODY_MAX_BYTES",
        "a file upload",
    ),
    (re.compile(r"/(api|admin)/"), "API_BODY_MAX_BYTES", "the farmer API"),
    (re.compile(r""), "PAGE_BODY_MAX_BYTES", "a page or the login form"),
]


def limit_for(path: str) -> tuple[int, str]:
    """The largest body this path takes, in bytes, and what the limit is for."""
    for pattern, setting, what in ROUTES:
        if pattern.match(path):
            return int(getattr(settings, setting)), what
    raise AssertionError("the last route matches every path")


class BodyLimit:
    """ASGI middleware: answers 413 to a body over its route's limit, before the app reads it."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit, what = limit_for(scope["path"])
        declared = _content_length(scope)
        if declared is not None:
            # The server reads no more than the declared length for this request.
            if declared > limit:
                await _refuse(send, limit, what)
            else:
                await self.app(scope, receive, send)
            return
        await _Counted(self.app, limit, what)(scope, receive, send)


class _Counted:
    """One request without a declared length: its chunks counted as the app reads them.

    Past the limit the app is told the client went away (Django and the agent
    routes then give up on the request) and the client gets the 413; whatever the
    app still sends is dropped."""

    def __init__(self, app, limit: int, what: str) -> None:
        self.app, self.limit, self.what = app, limit, what
        self.received = 0
        self.started = self.refused = False

    async def __call__(self, scope, receive, send) -> None:
        async def counted_receive():
            if self.refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                self.received += len(message.get("body", b""))
                if self.received > self.limit:
                    self.refused = True
                    if not self.started:
                        await _refuse(send, self.limit, self.what)
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message) -> None:
            if self.refused:
                return
            if message["type"] == "http.response.start":
                self.started = True
            await send(message)

        await self.app(scope, counted_receive, guarded_send)


def _content_length(scope) -> int | None:
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None  # the server refuses a malformed length before we see it
    return None


async def _refuse(send, limit: int, what: str) -> None:
    body = orjson.dumps(
        {
            "error": f"the request body is larger than {limit} bytes, the limit for {what}",
            "limit_bytes": limit,
        }
    )
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        # The rest of the body is never read: the connection cannot carry another request.
        (b"connection", b"close"),
    ]
    await send({"type": "http.response.start", "status": 413, "headers": headers})
    await send({"type": "http.response.body", "body": body})
