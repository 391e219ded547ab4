"""The agent loop's timing in virtual time: report rates hold whatever the step's jitter."""

import random
from typing import Any

import pytest

from agents.behaviours.runner import AgentRunner
from agents.clock import ManualClock


class StubLink:
    def __init__(self) -> None:
        self.samples: list[dict[str, Any]] = []
        self.answer_count = 0
        self.latest_answer: dict[str, Any] | None = None

    def submit(self, sample: dict[str, Any]) -> None:
        self.samples.append(sample)

    def seconds_since_answer(self) -> float:
        return 0.0


class StubM2M:
    dropped_total = 0

    def poll(self) -> list:
        return []


class Driving:
    """A behaviour that is always on the move, in whatever state a test sets."""

    kind = "robot"
    moving = True

    def __init__(self) -> None:
        self.state = "going_to_field"

    def on_message(self, message: Any) -> None:
        pass

    def on_answer(self, answer: dict[str, Any]) -> None:
        pass

    def tick(self, dt_s: float, link_age_s: float) -> None:
        pass

    def sample(self) -> dict[str, Any]:
        return {"state": self.state, "extras": {}}


def run_steps(runner: AgentRunner, clock: ManualClock, seconds: float, step_s: float) -> None:
    """Ticks on a fixed grid, each one woken a little late by a varying amount, as a
    real loop's are (a sleep never ends exactly on time)."""
    rng = random.Random(3)
    for k in range(round(seconds / step_s)):
        late_s = rng.uniform(0.0, 0.002)
        clock.advance(k * step_s + late_s - clock.now())
        runner.tick()


@pytest.mark.parametrize("step_s", [0.05, 0.02])
def test_a_moving_vehicle_reports_at_5_hz_whatever_the_step(step_s):
    clock, link, behaviour = ManualClock(), StubLink(), Driving()
    runner = AgentRunner(behaviour, link, StubM2M(), clock, tick_s=step_s)  # type: ignore[arg-type]
    run_steps(runner, clock, 10.0, step_s)
    assert len(link.samples) == 50  # every 0.2 s, none a step late


def test_a_change_of_state_is_reported_at_the_step_it_happens():
    clock, link, behaviour = ManualClock(), StubLink(), Driving()
    runner = AgentRunner(behaviour, link, StubM2M(), clock, tick_s=0.05)  # type: ignore[arg-type]
    run_steps(runner, clock, 0.65, 0.05)  # samples at 0, 0.2, 0.4, 0.6; the next due at 0.8
    before = len(link.samples)
    behaviour.state = "stopped"
    clock.advance(0.05)
    runner.tick()
    assert len(link.samples) == before + 1 and link.samples[-1]["state"] == "stopped"
