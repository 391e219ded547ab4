"""The agents' HTTP to the server: one kept-alive connection, compact JSON, back-off.

Shared by the link (agents/link.py: reports, camera frames) and the doorbell
(agents/doorbell.py), each with a session of its own.
"""

from __future__ import annotations

import http.client
import json
import random
import socket
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit


@dataclass
class Backoff:
    """Exponential back-off in real seconds: 0.2, 0.4, ... up to `max_s`, each delay
    drawn from the upper half of its step, so a fleet that lost the server at the same
    moment does not come back to it in the same instant."""

    first_s: float = 0.2
    max_s: float = 2.0
    current_s: float = field(default=0.0)

    def fail(self) -> float:
        self.current_s = (
            self.first_s if self.current_s == 0 else min(self.max_s, self.current_s * 2)
        )
        return self.current_s * random.uniform(0.5, 1.0)

    def reset(self) -> None:
        self.current_s = 0.0


def json_body(value: Any) -> bytes:
    """Compact UTF-8 JSON; a NaN or an infinity is a ValueError, never invalid JSON on the wire."""
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"), allow_nan=False).encode()


@dataclass(frozen=True)
class HttpAnswer:
    status_code: int
    content: bytes

    @property
    def text(self) -> str:
        return self.content.decode("utf-8", errors="replace")

    def json(self) -> Any:
        """The body as JSON; ValueError when it is not (a proxy's error page, say)."""
        return json.loads(self.content)


class HttpSession:
    """One keep-alive HTTP/1.1 connection to the server, one request at a time.

    The standard library's http.client: the link posts one report at a time
    from one thread, which is all a pool would give it. Any failure closes the
    connection, so the next post starts on a fresh one. A connection the server
    closed while it sat idle (a keep-alive timeout, a restart) is found out by
    the next post; that post is sent once more on a new connection, which is
    harmless because the server stores samples by (boot_id, seq).
    Errors are the standard library's: OSError (refused, reset, timed out,
    unresolvable) and http.client.HTTPException (a broken answer).
    """

    def __init__(self, base_url: str, headers: Mapping[str, str], timeout_s: float) -> None:
        parts = urlsplit(base_url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"the server URL must be http:// or https://, not {base_url!r}")
        self._https = parts.scheme == "https"
        self._host = parts.hostname
        self._port = parts.port
        self._prefix = parts.path.rstrip("/")  # a server behind a path: https://host/fleet
        self._headers = dict(headers)
        self._timeout_s = timeout_s
        self._conn: http.client.HTTPConnection | None = None
        self._aborted = False

    def post(self, path: str, body: bytes, content_type: str) -> HttpAnswer:
        reused = self._conn is not None and self._conn.sock is not None
        try:
            return self._post(path, body, content_type)
        except (ConnectionResetError, BrokenPipeError):  # RemoteDisconnected is one of these
            if not reused or self._aborted:
                raise
        return self._post(path, body, content_type)  # closed while idle: once more, on a new one

    def _post(self, path: str, body: bytes, content_type: str) -> HttpAnswer:
        if self._aborted:
            raise ConnectionAbortedError("the session was aborted")
        if self._conn is None:
            connection = http.client.HTTPSConnection if self._https else http.client.HTTPConnection
            self._conn = connection(self._host, self._port, timeout=self._timeout_s)
        headers = {**self._headers, "Content-Type": content_type}
        try:
            self._conn.request("POST", self._prefix + path, body=body, headers=headers)
            response = self._conn.getresponse()
            return HttpAnswer(response.status, response.read())  # read all: it is reused
        except BaseException:
            self.close()  # whatever state it was left in, the next post starts afresh
            raise

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def abort(self) -> None:
        """From another thread: end a request that is waiting for its answer, and
        refuse every later one."""
        self._aborted = True
        conn = self._conn
        if conn is not None and conn.sock is not None:
            try:
                conn.sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
