"""The agent's directive gate: what each answer means for the task in hand."""

import time

from agents.directives import CARRY_ON, HALT, NONE, START, DirectiveGate
from agents.protocol import iso_utc


def directive(task_id: int, revision: int, expires_at: float | None = None) -> dict:
    return {
        "task_id": task_id,
        "revision": revision,
        "kind": "follow_waypoints",
        "params": {"waypoints": []},
        "expires_at": iso_utc(expires_at) if expires_at else None,
    }


def test_a_new_pair_starts_once_and_then_means_carry_on():
    gate, now = DirectiveGate(), time.time()
    first = gate.read(directive(12, 3), now, carrying=None)
    assert first.action == START and first.directive is not None
    assert first.directive.key == (12, 3)
    assert gate.read(directive(12, 3), now, carrying=(12, 3)).action == CARRY_ON


def test_a_withdrawn_directive_halts_the_task_in_hand():
    gate, now = DirectiveGate(), time.time()
    gate.read(directive(12, 3), now, carrying=None)
    order = gate.read(None, now, carrying=(12, 3))
    assert order.action == HALT and order.why
    assert gate.halts == 1


def test_no_directive_with_nothing_in_hand_is_nothing():
    assert DirectiveGate().read(None, time.time(), carrying=None).action == NONE


def test_a_replacing_directive_starts_the_new_task():
    gate, now = DirectiveGate(), time.time()
    gate.read(directive(12, 3), now, carrying=None)
    order = gate.read(directive(13, 4), now, carrying=(12, 3))
    assert order.action == START and order.directive.key == (13, 4)


def test_an_expired_directive_is_never_started_and_halts_what_it_replaces():
    gate, now = DirectiveGate(), time.time()
    assert gate.read(directive(5, 1, expires_at=now - 1), now, carrying=None).action == NONE
    assert gate.ignored_expired == 1
    gate.read(directive(6, 2), now, carrying=None)
    replaced = gate.read(directive(7, 3, expires_at=now - 1), now, carrying=(6, 2))
    assert replaced.action == HALT and "expired" in replaced.why


def test_a_task_under_way_carries_on_past_its_expiry():
    """Expiry is about starting: the server keeps a running task's directive."""
    gate, now = DirectiveGate(), time.time()
    gate.read(directive(12, 3, expires_at=now + 1), now, carrying=None)
    assert gate.read(directive(12, 3, expires_at=now + 1), now + 5, (12, 3)).action == CARRY_ON


def test_a_repeated_pair_after_the_task_ended_is_not_started_again():
    """The robot finished (or halted) the task; its last status is still on the way."""
    gate, now = DirectiveGate(), time.time()
    gate.read(directive(12, 3), now, carrying=None)
    assert gate.read(directive(12, 3), now, carrying=None).action == NONE


def test_a_lower_revision_is_never_started_and_does_not_carry_the_task_in_hand():
    gate, now = DirectiveGate(), time.time()
    gate.read(directive(12, 3), now, carrying=None)
    gate.read(directive(12, 4), now, carrying=(12, 3))
    assert gate.read(directive(12, 2), now, carrying=None).action == NONE
    assert gate.read(directive(12, 3), now, carrying=(12, 4)).action == HALT


def test_an_unreadable_directive_halts_and_is_never_started():
    gate, now = DirectiveGate(), time.time()
    assert gate.read({"task_id": "x"}, now, carrying=(1, 1)).action == HALT
    assert gate.read({"kind": "stop"}, now, carrying=None).action == NONE
