"""Virtual time for agents: real time for the demo, much faster for tests.

Everything that reasons about time inside an agent (control steps, lease,
leader-stream staleness, battery drain) reads `clock.now()`, virtual seconds.
Wire timestamps are different: docs/protocol.md says `t` is the wall clock
when the sample was taken, so a simulator running 20x still stamps samples
with `clock.wall()`.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Virtual seconds since an arbitrary origin (monotonic)."""
        ...

    def wall(self) -> float:
        """Wall-clock unix seconds, for wire timestamps."""
        ...

    def sleep(self, virtual_s: float) -> None:
        """Let `virtual_s` virtual seconds pass."""
        ...

    @property
    def speedup(self) -> float: ...


class VirtualClock:
    """Virtual time running `speedup` times faster than the monotonic clock."""

    def __init__(self, speedup: float = 1.0) -> None:
        if speedup <= 0:
            raise ValueError(f"speedup must be positive, got {speedup}")
        self._speedup = float(speedup)
        self._origin_real = time.monotonic()

    @property
    def speedup(self) -> float:
        return self._speedup

    def now(self) -> float:
        return (time.monotonic() - self._origin_real) * self._speedup

    def wall(self) -> float:
        return time.time()

    def sleep(self, virtual_s: float) -> None:
        if virtual_s > 0:
            time.sleep(virtual_s / self._speedup)

    def real_seconds(self, virtual_s: float) -> float:
        return virtual_s / self._speedup


class ManualClock:
    """A clock that moves only when told: for unit tests of behaviours.

    `sleep` advances time instead of waiting, so code under test that sleeps
    runs instantly and deterministically.
    """

    def __init__(self, start_s: float = 0.0, wall_start: float = 1_797_000_000.0) -> None:
        self._now = start_s
        self._wall_offset = wall_start - start_s
        self._lock = threading.Lock()

    @property
    def speedup(self) -> float:
        return 1.0

    def now(self) -> float:
        with self._lock:
            return self._now

    def wall(self) -> float:
        return self.now() + self._wall_offset

    def advance(self, dt_s: float) -> None:
        with self._lock:
            self._now += dt_s

    def sleep(self, virtual_s: float) -> None:
        if virtual_s > 0:
            self.advance(virtual_s)
