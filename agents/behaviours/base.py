"""Explicit state machines: a table of allowed transitions, every transition logged.

A behaviour changes state only through `go(to, reason)`. A transition the table
does not allow raises TransitionRefused with a sentence a farmer can read
("cannot unplug: nothing is plugged"), which the behaviour turns into a failed
task status instead of a crash.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

from agents.m2m import Message

log = logging.getLogger("agents.behaviours")


class TransitionRefused(Exception):
    """A transition the state machine does not allow from its current state."""


@dataclass(frozen=True)
class Transition:
    at: float
    source: str
    target: str
    reason: str


class StateMachine:
    """Current state, the allowed transitions, and the history of every change."""

    TRANSITIONS: ClassVar[dict[str, frozenset[str]]] = {}

    def __init__(self, name: str, initial: str, now: Callable[[], float]) -> None:
        if initial not in self.TRANSITIONS:
            raise ValueError(f"unknown initial state {initial!r}")
        self.name = name
        self.state = initial
        self._now = now
        self.entered_at = now()
        self.history: list[Transition] = []

    def can_go(self, target: str) -> bool:
        return target == self.state or target in self.TRANSITIONS[self.state]

    def go(self, target: str, reason: str) -> None:
        if target == self.state:
            return
        if target not in self.TRANSITIONS:
            raise ValueError(f"unknown state {target!r}")
        if target not in self.TRANSITIONS[self.state]:
            raise TransitionRefused(f"{self.name}: cannot go from {self.state} to {target}")
        now = self._now()
        log.info("%s: %s -> %s (%s)", self.name, self.state, target, reason)
        self.history.append(Transition(now, self.state, target, reason))
        self.state, self.entered_at = target, now

    def time_in_state(self) -> float:
        return self._now() - self.entered_at


class StatusSink(Protocol):
    """Where task status goes: the Link in an agent, a recorder in tests."""

    def report_task_status(
        self, task_id: int, revision: int, status: str, progress: float, message: str = ""
    ) -> None: ...


class Behaviour(Protocol):
    """What the agent loop drives: one per vehicle kind."""

    kind: str
    state: str

    def on_answer(self, answer: dict[str, Any]) -> None: ...

    def on_message(self, message: Message) -> None: ...

    def tick(self, dt_s: float, link_age_s: float) -> None: ...

    def sample(self) -> dict[str, Any]: ...

    @property
    def moving(self) -> bool: ...


def fix_fields(fix: Any) -> dict[str, Any]:
    """A Fix as the wire's sample fields; unknown values are null."""
    return {
        "lat": None if fix.lat is None else round(fix.lat, 8),
        "lon": None if fix.lon is None else round(fix.lon, 8),
        "heading": None if fix.heading_deg is None else round(fix.heading_deg % 360.0, 2),
        "speed": None if fix.speed_mps is None else round(abs(fix.speed_mps), 3),
    }
