"""Every state machine's table, pair by pair: allowed moves log, the rest are refused."""

import itertools
import logging

import pytest

from agents.behaviours.base import StateMachine, TransitionRefused
from agents.behaviours.charger import ChargerBehaviour
from agents.behaviours.robot import RobotBehaviour
from agents.behaviours.tractor import TractorBehaviour
from agents.clock import ManualClock

MACHINES = [RobotBehaviour, ChargerBehaviour, TractorBehaviour]


def pairs(machine: type[StateMachine]):
    states = sorted(machine.TRANSITIONS)
    for source, target in itertools.product(states, states):
        if source != target:
            yield pytest.param(machine, source, target, id=f"{machine.kind}:{source}->{target}")


def bare(machine: type[StateMachine], state: str) -> StateMachine:
    """Only the state machine part, in a given state (no hardware needed for the table)."""
    instance = machine.__new__(machine)
    StateMachine.__init__(instance, "unit", state, ManualClock().now)
    return instance


@pytest.mark.parametrize("machine, source, target", [p for m in MACHINES for p in pairs(m)])
def test_each_transition_is_either_logged_or_refused(machine, source, target, caplog):
    caplog.set_level(logging.INFO, logger="agents.behaviours")
    unit = bare(machine, source)
    if target in machine.TRANSITIONS[source]:
        unit.go(target, "because")
        assert unit.state == target
        assert unit.history[-1].source == source and unit.history[-1].target == target
        assert f"unit: {source} -> {target} (because)" in caplog.text
    else:
        with pytest.raises(TransitionRefused, match=f"cannot go from {source} to {target}"):
            unit.go(target, "because")
        assert unit.state == source and unit.history == []


@pytest.mark.parametrize("machine", MACHINES, ids=lambda m: m.kind)
def test_every_state_can_be_reached_and_left(machine):
    table = machine.TRANSITIONS
    reachable = set().union(*table.values())
    for state, targets in table.items():
        assert targets, f"{state} is a dead end"
        assert targets <= set(table), f"{state} leads to an unknown state"
    assert set(table) - reachable <= set(), "a state nothing leads to"


def test_going_to_the_same_state_is_no_transition():
    unit = bare(RobotBehaviour, "idle")
    unit.go("idle", "again")
    assert unit.history == []


def test_an_unknown_state_is_a_programming_error_not_a_refusal():
    unit = bare(ChargerBehaviour, "at_wall")
    with pytest.raises(ValueError, match="unknown state"):
        unit.go("flying", "test")
