import itertools
import math

import pytest

from agents.control.formation import (
    Formation,
    FormationChange,
    Slot,
    UncoveredStrip,
    assign_slots,
    lateral_order,
)
from agents.control.reference import LeaderState
from agents.geo import UtmFrame

WIDTH_M = 7.0
ALL_SLOTS = [Slot(side, i) for side in ("left", "right") for i in (1, 2, 3)]


def formations() -> list[dict[str, Slot]]:
    """Every formation of up to six followers in slots 1-3 on either side."""
    result = []
    for n in range(1, len(ALL_SLOTS) + 1):
        for chosen in itertools.combinations(ALL_SLOTS, n):
            result.append({f"robot{k}": slot for k, slot in enumerate(chosen)})
    return result


def test_the_others_close_up_on_their_own_side() -> None:
    slots = {"A": Slot("right", 1), "B": Slot("right", 2), "C": Slot("left", 1)}
    del slots["A"]
    assert assign_slots(slots) == {"B": Slot("right", 1), "C": Slot("left", 1)}


def test_reassignment_never_makes_paths_cross() -> None:
    # For every formation and every follower leaving, moving all of them at once
    # from old to new slot (any common fraction s) keeps them strictly in order.
    for slots in formations():
        for leaving in slots:
            before = {n: s for n, s in slots.items() if n != leaving}
            if not before:
                continue
            after = assign_slots(before)
            assert set(after) == set(before)
            assert lateral_order(after, WIDTH_M) == lateral_order(before, WIDTH_M)
            for s in (0.0, 0.25, 0.5, 0.75, 1.0):
                lateral = sorted(
                    (1 - s) * before[n].lateral_m(WIDTH_M) + s * after[n].lateral_m(WIDTH_M)
                    for n in before
                )
                lateral = sorted([*lateral, 0.0])  # the tractor, too
                gaps = [b - a for a, b in itertools.pairwise(lateral)]
                assert min(gaps) >= WIDTH_M - 1e-9  # never closer than a working width


def test_no_follower_changes_side_or_moves_outwards() -> None:
    for slots in formations():
        for leaving in slots:
            before = {n: s for n, s in slots.items() if n != leaving}
            for name, slot in assign_slots(before).items():
                assert slot.side == before[name].side
                assert slot.index <= before[name].index


def drive_north(formation: Formation, y0: float, y1: float) -> None:
    for k in range(round((y1 - y0) / 0.17)):
        change = formation.update(LeaderState(0.0, y0 + 0.17 * k, math.pi / 2, 1.7, 0.0), 0.1)
        assert change is None


def test_slots_change_at_the_next_headland_not_at_once() -> None:
    formation = Formation(WIDTH_M, {"A": Slot("right", 1), "B": Slot("right", 2)})
    drive_north(formation, 0.0, 40.0)
    strip = formation.leave("A", LeaderState(0.0, 40.0, math.pi / 2, 1.7), (7.0, 40.0))
    assert formation.command_for("B") == ("right", 14.0)  # still, mid-row
    drive_north(formation, 40.0, 100.0)
    change = None
    heading = math.pi / 2
    for _ in range(100):  # a right-hand headland turn, R = 6 m
        heading -= 1.7 / 6.0 * 0.1
        change = change or formation.update(LeaderState(0.0, 100.0, heading, 1.7, -1.7 / 6), 0.1)
    assert change is not None
    assert change.slots == {"B": ("right", 7.0)}
    assert change.uncovered == [strip]
    assert strip.end_xy == pytest.approx((7.0, 100.0), abs=0.2)
    assert strip.length_m == pytest.approx(60.0, abs=0.2)


def headland(formation: Formation) -> FormationChange | None:
    change, heading = None, math.pi / 2
    for _ in range(100):  # a right-hand headland turn, R = 6 m
        heading -= 1.7 / 6.0 * 0.1
        change = change or formation.update(LeaderState(0.0, 100.0, heading, 1.7, -1.7 / 6), 0.1)
    return change


def test_a_follower_back_from_charging_joins_outermost_at_the_next_headland() -> None:
    formation = Formation(WIDTH_M, {"B": Slot("right", 1)})
    drive_north(formation, 0.0, 40.0)
    formation.join("A", "right")
    assert not formation.has_slot("A")  # it waits for the headland
    drive_north(formation, 40.0, 100.0)
    change = headland(formation)
    assert change is not None
    assert change.slots == {"B": ("right", 7.0), "A": ("right", 14.0)}
    with pytest.raises(ValueError):
        formation.join("C", "back")


def test_an_uncovered_strip_becomes_an_event_with_a_polygon() -> None:
    frame = UtmFrame.around(60.8707, 10.6108)
    x, y = frame.to_xy(60.8707, 10.6108)
    strip = UncoveredStrip("Alsvinn", 7.0, (x, y), math.pi / 2, end_xy=(x, y + 50.0))
    event = strip.event(frame)
    assert event["kind"] == "uncovered_strip"
    assert event["length_m"] == 50.0
    assert "Alsvinn" in str(event["message"])
    polygon = event["polygon"]
    assert isinstance(polygon, list) and len(polygon) == 4
    lats = [p[0] for p in polygon]
    assert max(lats) - min(lats) == pytest.approx(50.0 / 111_200.0, rel=0.01)
