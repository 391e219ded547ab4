"""The agents' reports are written by a thread each server process keeps, in groups.

Why a thread: under ASGI each request would run its database work in a thread
made for it, with a connection made for it; with SQLite 64 agents then held 64
write attempts queued in SQLite's busy handler (bench/: p99 7.1 s).

Why groups: every report waiting when the writer is free goes into one
transaction. A commit is the expensive part of a small write (PostgreSQL flushes
its log; with SQLite the write lock is taken per transaction), so under load the
cost is shared, and with one agent nothing waits. If any report of a group fails,
the group is rolled back and each of its reports is written again on its own, so
one bad report never costs the others (savepoints would do the same at two more
round trips per report, on the path where nothing fails).

Why a turn: with SQLite the writers of all server processes take turns through a
lock file (fleet/write_turn.py).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import queue
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from django.db import DEFAULT_DB_ALIAS, DatabaseError, connection, connections, transaction
from django.db.backends.base.base import BaseDatabaseWrapper

from fleet import rows
from fleet.live import held_messages, send_soon
from fleet.write_turn import NoTurn, SqliteTurn

# A group is at most this many reports or samples, so one process's group never
# keeps the other process from writing for long (a batch of 50 takes ~1 ms).
GROUP_REPORTS, GROUP_SAMPLES = 32, 1000
log = logging.getLogger(__name__)


@dataclass
class _Job:
    work: Callable[..., Any]
    args: tuple
    samples: int
    future: asyncio.Future
    loop: asyncio.AbstractEventLoop


class ReportWriter:
    def __init__(self, sqlite: bool) -> None:
        self.jobs: queue.SimpleQueue[_Job] = queue.SimpleQueue()
        self.sqlite = sqlite
        self.turn: SqliteTurn | NoTurn = SqliteTurn() if sqlite else NoTurn()
        self.started = False
        self.lock = threading.Lock()
        # A test inside a transaction of its own lends its connection (tests/conftest.py),
        # as Django's live server thread borrows it; one group at a time uses it.
        self.borrowed: BaseDatabaseWrapper | None = None
        self.borrowed_lock = threading.Lock()
        self.groups_written = 0  # groups committed (or rolled back and written alone)

    async def run(self, work, *args, samples: int = 0):
        """work(*args) on a writer thread, inside the group's transaction."""
        self._start()
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self.jobs.put(_Job(work, args, samples, future, loop))
        return await future

    def _start(self) -> None:
        with self.lock:
            if not self.started:
                threading.Thread(target=self._serve, name="agent-reports", daemon=True).start()
                self.started = True

    def _serve(self) -> None:
        while True:
            group = self._next_group()
            try:
                outcomes, messages = self._write(group)
            except Exception as problem:  # noqa: BLE001 - the lock file or the connection
                # failed outside a report: answer every report (503) and keep writing.
                log.exception("the report writer could not write a group")
                outcomes, messages = [problem] * len(group), []
            # One wake-up of the event loop for the whole group, not one per report.
            by_loop: dict[asyncio.AbstractEventLoop, list] = {}
            for job, outcome in zip(group, outcomes, strict=True):
                by_loop.setdefault(job.loop, []).append((job.future, outcome))
            for n, (loop, settled) in enumerate(by_loop.items()):
                try:
                    loop.call_soon_threadsafe(_deliver, settled, messages if n == 0 else [])
                except RuntimeError:  # that loop has closed: nobody waits for these answers
                    pass

    def _next_group(self) -> list[_Job]:
        group = [self.jobs.get()]
        samples = group[0].samples
        while len(group) < GROUP_REPORTS and samples < GROUP_SAMPLES:
            try:
                job = self.jobs.get_nowait()
            except queue.Empty:
                break
            group.append(job)
            samples += job.samples
        return group

    def _write(self, group: list[_Job]) -> tuple[list, list]:
        with self._connection() as own, held_messages() as messages, self.turn:
            try:
                try:
                    with transaction.atomic():
                        # The turn is for writing: it is given back as soon as the group
                        # has committed, before the commit's other callbacks (jobs that
                        # run in-process without Redis, e-mail) start.
                        transaction.on_commit(self.turn.release)
                        outcomes = [job.work(*job.args) for job in group]
                except Exception:  # noqa: BLE001 - rolled back; each report again, alone
                    messages.clear()
                    if own:
                        connection.close_if_unusable_or_obsolete()
                    outcomes = [_alone(job, own) for job in group]
            finally:
                self.groups_written += 1
                if not self.sqlite and own:
                    connection.close()  # back to the process's pool
        return outcomes, list(messages)

    @contextlib.contextmanager
    def _connection(self) -> Iterator[bool]:
        """True on the writer's own connection; False on a test's borrowed one, which
        is never closed here (it holds the test's transaction)."""
        borrowed = self.borrowed
        if borrowed is None:
            yield True
            return
        with self.borrowed_lock, rows.lent(borrowed):
            connections[DEFAULT_DB_ALIAS] = borrowed
            try:
                yield False
            finally:
                del connections[DEFAULT_DB_ALIAS]


def _alone(job: _Job, own_connection: bool = True):
    try:
        with transaction.atomic():
            return job.work(*job.args)
    except DatabaseError as problem:
        if own_connection:
            connection.close()  # never reuse a connection that failed
        return problem
    except Exception as problem:  # noqa: BLE001 - handed to the request that sent it
        return problem


def _deliver(settled: list[tuple[asyncio.Future, object]], messages: list) -> None:
    """In the event loop: each report's answer, then the group's live messages."""
    for future, outcome in settled:
        if future.cancelled():
            continue
        if isinstance(outcome, BaseException):
            future.set_exception(outcome)
        else:
            future.set_result(outcome)
    if messages:
        send_soon(messages)
