"""Advice for the tractor's driver when a follower cannot keep its slot.

A pure function, called by the server's cab page with what the followers
report (`slot_error_m`, `saturated`, `slot_speed_mps`, their speed limit).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

TROUBLE_SLOT_ERROR_M = 0.5
CATCH_UP_S = 10.0  # give a follower that is behind this long to get back
MAX_CATCH_UP_MPS = 0.3
SPEED_MARGIN = 0.9  # leave the follower this share of its limit, the rest for steering
MIN_ADVICE_KMH = 1.0


@dataclass
class FollowerReport:
    name: str
    slot_error_m: float
    saturated: bool
    max_speed_mps: float
    slot_speed_mps: float  # how fast its slot moves now


@dataclass
class DriverAdvice:
    target_speed_kmh: float
    message: str
    followers: list[str]  # the ones that need it


def sustainable_leader_speed_mps(leader_speed_mps: float, follower: FollowerReport) -> float:
    """The tractor speed at which this follower keeps (or regains) its slot.

    Its slot moves `ratio` times as fast as the tractor (1 for a back slot
    or through a turn handled as the default does, 1 + λ/R on the outside of
    a turn in the tractor's frame), and a follower that is behind needs a
    little more to catch up.
    """
    ratio = follower.slot_speed_mps / leader_speed_mps if leader_speed_mps > 0.3 else 1.0
    ratio = max(ratio, 1e-3)
    catch_up = min(MAX_CATCH_UP_MPS, follower.slot_error_m / CATCH_UP_S)
    return max(0.0, SPEED_MARGIN * follower.max_speed_mps - catch_up) / ratio


def driver_advice(
    leader_speed_mps: float, followers: Sequence[FollowerReport]
) -> DriverAdvice | None:
    """'slow down to N km/h' when a follower is saturated or falling behind, else None."""
    troubled = [f for f in followers if f.saturated or f.slot_error_m > TROUBLE_SLOT_ERROR_M]
    if not troubled:
        return None
    allowed_mps = min(sustainable_leader_speed_mps(leader_speed_mps, f) for f in troubled)
    if allowed_mps >= leader_speed_mps:
        return None  # it is catching up at this speed already
    kmh = max(MIN_ADVICE_KMH, math.floor(allowed_mps * 3.6 * 2.0) / 2.0)  # down to 0.5 km/h
    names = sorted(f.name for f in troubled)
    return DriverAdvice(kmh, f"slow down to {kmh:g} km/h", names)
