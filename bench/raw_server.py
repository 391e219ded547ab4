"""`python -m bench.raw_server [fleet.server's options]`: the yardstick for the server alone.

fleet.server's own main, so the same uvicorn with the same options (uvloop,
httptools, workers, logging, proxy headers), serving an ASGI application that
reads the request's body and answers at once: what a request costs before any
of the project's code runs.
"""

import sys

from fleet import server

ANSWER = b'{"ok": true}'
HEADERS = [(b"content-type", b"application/json"), (b"content-length", b"12")]


async def app(scope, receive, send) -> None:
    if scope["type"] != "http":
        return
    more = True
    while more:
        message = await receive()
        more = message.get("more_body", False) and message["type"] == "http.request"
    await send({"type": "http.response.start", "status": 200, "headers": HEADERS})
    await send({"type": "http.response.body", "body": ANSWER})


if __name__ == "__main__":
    sys.exit(server.main(app="bench.raw_server:app"))
