"""The writers' turn: with SQLite, the writers of every server process take turns
through a lock file, queued by the kernel.

SQLite's busy handler polls with sleeps of 1, 2, 5 ... 100 ms, so with two
processes the waiting one slept while the lock was free and the other went again
(bench/: one core of two busy, p99 0.9 s). The agents' report writers
(vehicles/agent/writer.py) and the farmer's commands (tasks/services.py) both
take it; PostgreSQL takes concurrent writers and needs no turn.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Callable, Iterator
from functools import wraps
from typing import ParamSpec, TypeVar

from django.db import connection

P = ParamSpec("P")
R = TypeVar("R")


class SqliteTurn:
    """The turn of one lock file description (flock excludes descriptions, not
    threads): a writer keeps one for its life."""

    def __init__(self) -> None:
        self.fd: int | None = None
        self.held = False

    def close(self) -> None:
        if self.fd is not None and self.fd >= 0:
            os.close(self.fd)
        self.fd = None

    def __enter__(self) -> None:
        if self.fd is None:
            self.fd = _turn_file(str(connection.settings_dict["NAME"]))
        if self.fd >= 0:
            fcntl.flock(self.fd, fcntl.LOCK_EX)
            self.held = True

    def __exit__(self, *exc: object) -> None:
        self.release()

    def release(self) -> None:
        if self.held and self.fd is not None and self.fd >= 0:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
        self.held = False


class NoTurn(contextlib.nullcontext[None]):
    def release(self) -> None:
        pass


@contextlib.contextmanager
def farmers_turn() -> Iterator[None]:
    """For a farmer's command: the report writers' turn, so that a Stop queues
    behind at most one group of reports, instead of polling SQLite's busy handler
    while the writers take the lock again and again (bench/stop.py: the Stop
    request's p99 was 137 ms with reports at full rate). A new lock file
    description each time, so a farmer's thread never shares a writer's."""
    if connection.vendor != "sqlite":
        yield
        return
    turn = SqliteTurn()
    try:
        with turn:
            yield
    finally:
        turn.close()


def in_farmers_turn(command: Callable[P, R]) -> Callable[P, R]:
    """A farmer's command run in the writers' turn, taken before its transaction
    begins (taken inside it, a report group could hold SQLite's lock meanwhile)."""

    @wraps(command)
    def in_turn(*args: P.args, **kwargs: P.kwargs) -> R:
        with farmers_turn():
            return command(*args, **kwargs)

    return in_turn


def _turn_file(database: str) -> int:
    """The lock file beside the database file; -1 for an in-memory database (tests),
    which no other process can open anyway."""
    if database.startswith("file:") or database == ":memory:":
        return -1
    return os.open(f"{database}.report-turn", os.O_RDWR | os.O_CREAT, 0o600)
