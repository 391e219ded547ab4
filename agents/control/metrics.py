"""How well a follower kept its slot: the measures the scenarios (agents/scenarios/)
and the server's session analysis (tasks/analysis/) both report, so that a field
session and a simulated one are judged by the same rules."""

from __future__ import annotations

import math

RECONVERGED_M = 0.2  # back in its slot: a slot error under this ...
RECONVERGED_HOLD_S = 2.0  # ... held this long
SETTLE_WINDOW_S = 10.0  # after a turn (and at the start) rows count as straight only after this


def rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else 0.0


def rounded(value: float | None, digits: int = 3) -> float | None:
    return None if value is None else round(value, digits)
