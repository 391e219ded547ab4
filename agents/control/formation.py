"""Several followers: slots at multiples of the working width, and closing up when one leaves.

A slot is a side and an index: ('right', 2) is two working widths to the
tractor's right. When a follower leaves (charging, fault, Stop) its strip of
the current row stays unworked; at the next headland the others close up.
Closing up keeps every follower on its side and keeps their order outwards
from the tractor, so no follower ever has to cross another's path (or the
tractor's): see `assign_slots`.
"""

import math
from dataclasses import dataclass, field

from agents.control.reference import LeaderState
from agents.control.slot import TurnDetector
from agents.geo import UtmFrame

SIDES = ("left", "right")


@dataclass(frozen=True, order=True)
class Slot:
    side: str  # 'left' or 'right' of the tractor
    index: int  # 1 = next to the tractor

    def lambda_m(self, working_width_m: float) -> float:
        return self.index * working_width_m

    def lateral_m(self, working_width_m: float) -> float:
        """Signed offset from the tractor, left positive."""
        sign = 1.0 if self.side == "left" else -1.0
        return sign * self.lambda_m(working_width_m)


def assign_slots(slots: dict[str, Slot]) -> dict[str, Slot]:
    """Close the gaps: on each side, in order outwards, indices 1, 2, 3, ...

    Order-preserving on each side and never across the tractor, so the
    lateral order of all vehicles is the same before and after: moving every
    follower towards its new slot at once never makes two paths cross.
    """
    assigned: dict[str, Slot] = {}
    for side in SIDES:
        on_side = sorted((slot.index, name) for name, slot in slots.items() if slot.side == side)
        for new_index, (_, name) in enumerate(on_side, start=1):
            assigned[name] = Slot(side, new_index)
    return assigned


def lateral_order(slots: dict[str, Slot], working_width_m: float) -> list[str]:
    """Names from the far left to the far right, the tractor as ''."""
    offsets = {name: slot.lateral_m(working_width_m) for name, slot in slots.items()}
    offsets[""] = 0.0
    return sorted(offsets, key=lambda name: -offsets[name])


@dataclass
class UncoveredStrip:
    """Part of a row a follower left unworked."""

    follower: str
    width_m: float
    start_xy: tuple[float, float]
    heading_rad: float  # the row's direction
    end_xy: tuple[float, float] | None = None  # known at the next headland

    @property
    def length_m(self) -> float:
        if self.end_xy is None:
            return 0.0
        return math.hypot(self.end_xy[0] - self.start_xy[0], self.end_xy[1] - self.start_xy[1])

    def event(self, frame: UtmFrame | None = None) -> dict[str, object]:
        """What the runtime records as an Event (WGS84 corners when given the farm's frame)."""
        end = self.end_xy or self.start_xy
        payload: dict[str, object] = {
            "kind": "uncovered_strip",
            "message": f"{self.follower} left {self.length_m:.0f} m of its strip unworked",
            "follower": self.follower,
            "length_m": round(self.length_m, 1),
            "width_m": self.width_m,
        }
        if frame is not None:
            payload["polygon"] = [list(frame.to_latlon(x, y)) for x, y in self._corners(end)]
        return payload

    def _corners(self, end: tuple[float, float]) -> list[tuple[float, float]]:
        half = 0.5 * self.width_m
        nx, ny = -math.sin(self.heading_rad) * half, math.cos(self.heading_rad) * half
        (x0, y0), (x1, y1) = self.start_xy, end
        return [(x0 + nx, y0 + ny), (x1 + nx, y1 + ny), (x1 - nx, y1 - ny), (x0 - nx, y0 - ny)]


@dataclass
class FormationChange:
    """What changed at a headland: every follower's new (mode, λ) and the strips left."""

    slots: dict[str, tuple[str, float]]
    uncovered: list[UncoveredStrip]


@dataclass
class _Departure:
    strip: UncoveredStrip
    leader_xy: tuple[float, float]


@dataclass
class Formation:
    """The slots of a tractor's followers; call `update` with every leader state."""

    working_width_m: float
    slots: dict[str, Slot]
    turns: TurnDetector = field(default_factory=TurnDetector)

    # Reassign only once the tractor has really turned, not on a steering wiggle.
    headland_deviation_rad: float = math.radians(45.0)

    def __post_init__(self) -> None:
        self._departures: list[_Departure] = []
        self._joining: dict[str, str] = {}  # name -> side
        self._pending = False

    def has_slot(self, name: str) -> bool:
        return name in self.slots

    def command_for(self, name: str) -> tuple[str, float]:
        """(mode, lambda_m) to hand to the follower's `command`."""
        slot = self.slots[name]
        return slot.side, slot.lambda_m(self.working_width_m)

    def leave(self, name: str, leader: LeaderState, slot_xy: tuple[float, float]) -> UncoveredStrip:
        """A follower leaves here (its slot at slot_xy); the others close up at the headland."""
        del self.slots[name]
        heading = (
            self.turns.row_heading_rad if self.turns.row_heading_rad is not None else leader.theta
        )
        strip = UncoveredStrip(name, self.working_width_m, slot_xy, heading)
        self._departures.append(_Departure(strip, (leader.x, leader.y)))
        self._pending = True
        return strip

    def join(self, name: str, side: str) -> None:
        """A follower (back from charging) takes the outermost slot on `side` at the next headland.

        Outermost, so nobody already working has to move over for it.
        """
        if side not in SIDES:
            raise ValueError(f"a follower joins on the left or the right, not {side!r}")
        self._joining[name] = side
        self._pending = True

    def update(self, leader: LeaderState, dt: float) -> FormationChange | None:
        """In the next headland turn: close the strips and reassign slots."""
        self.turns.update(leader, dt)
        in_headland = (
            self.turns.in_turn and abs(self.turns.deviation_rad) > self.headland_deviation_rad
        )
        if not (in_headland and self._pending):
            return None
        self._pending = False
        strips = [self._close(d, leader) for d in self._departures]
        self._departures.clear()
        self.slots = assign_slots(self.slots)
        for name, side in self._joining.items():
            taken = [slot.index for slot in self.slots.values() if slot.side == side]
            self.slots[name] = Slot(side, max(taken, default=0) + 1)
        self._joining.clear()
        return FormationChange({name: self.command_for(name) for name in self.slots}, strips)

    @staticmethod
    def _close(departure: _Departure, leader: LeaderState) -> UncoveredStrip:
        """The strip ends level with where the tractor left the row."""
        strip = departure.strip
        c, s = math.cos(strip.heading_rad), math.sin(strip.heading_rad)
        along_m = (leader.x - departure.leader_xy[0]) * c + (leader.y - departure.leader_xy[1]) * s
        strip.end_xy = (strip.start_xy[0] + along_m * c, strip.start_xy[1] + along_m * s)
        return strip
