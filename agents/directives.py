"""What the directive in a server's answer means for the vehicle (docs/protocol.md).

A vehicle carries out a directive only while the server's answers carry it.
Every answer is read against the (task_id, revision) the vehicle is carrying
out, and gives one of four orders:

- `start`: a pair not seen before, not expired: begin it (it replaces anything
  in hand);
- `carry_on`: the answer carries the pair in hand;
- `halt`: the answer no longer carries the pair in hand (the farmer cancelled
  it, a newer command replaced it without a successor, it expired, or the
  answer names an old pair): stop that task now and go idle;
- `none`: nothing in hand and nothing new to start (a repeated pair, a lower
  revision, an expired directive, no directive at all).

Pairs are idempotent: once seen, a pair is never started again, so a task the
vehicle finished (or halted) is not begun a second time by an answer that
still carries it while its last status is on the way.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from agents.protocol import parse_iso_utc

log = logging.getLogger(__name__)

START, CARRY_ON, HALT, NONE = "start", "carry_on", "halt", "none"
Key = tuple[int, int]  # (task_id, revision)


@dataclass(frozen=True)
class Directive:
    task_id: int
    revision: int
    kind: str
    params: dict[str, Any]
    expires_at: float | None  # unix seconds

    @property
    def key(self) -> Key:
        return self.task_id, self.revision

    @classmethod
    def from_wire(cls, body: dict[str, Any]) -> Directive:
        expires = body.get("expires_at")
        return cls(
            task_id=int(body["task_id"]),
            revision=int(body["revision"]),
            kind=str(body["kind"]),
            params=dict(body.get("params") or {}),
            expires_at=parse_iso_utc(expires) if expires else None,
        )


@dataclass(frozen=True)
class Order:
    """What one answer tells the vehicle to do with its directive."""

    action: str  # START, CARRY_ON, HALT or NONE
    directive: Directive | None = None  # the one to start
    why: str = ""  # for a halt: in the farmer's words, for the task's last status


class DirectiveGate:
    """Reads each answer's directive against the pair the vehicle is carrying out."""

    def __init__(self) -> None:
        self._seen: dict[int, int] = {}  # task_id -> highest revision seen
        self.ignored_expired = 0
        self.halts = 0

    def read(self, body: Any, server_time: float, carrying: Key | None) -> Order:
        order = self._read(body, server_time, carrying)
        if order.action == HALT:
            self.halts += 1
            log.info("directive %s withdrawn (%s): halting", carrying, order.why)
        return order

    def _read(self, body: Any, server_time: float, carrying: Key | None) -> Order:
        if not body:
            return self._without(carrying, "the server no longer gives this task")
        try:
            directive = Directive.from_wire(body)
        except (KeyError, TypeError, ValueError, AttributeError) as problem:
            # An answer we cannot read does not carry our task either.
            log.error("unreadable directive %r: %s", body, problem)
            return self._without(carrying, "the server's directive could not be read")
        if directive.key == carrying:
            return Order(CARRY_ON)  # expiry is about starting: a task under way carries on
        seen = self._seen.get(directive.task_id)
        if seen is not None and directive.revision <= seen:
            return self._without(carrying, "the server gives an older task")
        self._seen[directive.task_id] = directive.revision
        if directive.expires_at is not None and directive.expires_at <= server_time:
            # Compared with the server's clock, so a vehicle with a wrong clock is still safe.
            self.ignored_expired += 1
            log.warning("directive %s expired; never started", directive.key)
            return self._without(carrying, "the task expired")
        return Order(START, directive)

    @staticmethod
    def _without(carrying: Key | None, why: str) -> Order:
        return Order(HALT, why=why) if carrying is not None else Order(NONE)
