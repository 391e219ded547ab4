"""The suite's one way to wait: on a condition, with a deadline, never a sleep that
times something. `check` is polled until it returns something true, which is returned."""

import asyncio
import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_until(
    check: Callable[[], T], timeout_s: float = 10.0, what: str = "", every_s: float = 0.05
) -> T:
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up after {timeout_s:g} s waiting for {what or check}")
        time.sleep(every_s)


async def wait_until_async(
    check: Callable[[], T], timeout_s: float = 10.0, what: str = "", every_s: float = 0.01
) -> T:
    """The same, in a test's event loop: the loop goes on serving while it waits."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up after {timeout_s:g} s waiting for {what or check}")
        await asyncio.sleep(every_s)
