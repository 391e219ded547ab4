import pytest

from agents.control.advice import FollowerReport, driver_advice


def report(**kw: float | bool) -> FollowerReport:
    values: dict = {
        "name": "Alsvinn",
        "slot_error_m": 0.05,
        "saturated": False,
        "max_speed_mps": 2.0,
        "slot_speed_mps": 1.67,
    }
    values.update(kw)
    return FollowerReport(**values)


def test_no_advice_while_every_follower_keeps_its_slot() -> None:
    assert driver_advice(1.67, [report()]) is None


def test_a_saturated_follower_asks_for_a_speed_from_its_limit() -> None:
    # Slot moves with the tractor at 2.2 m/s; 90 % of a 2.0 m/s limit is 1.8 m/s = 6.48 km/h.
    advice = driver_advice(2.2, [report(saturated=True, slot_speed_mps=2.2)])
    assert advice is not None
    assert advice.target_speed_kmh == 6.0
    assert advice.message == "slow down to 6 km/h"
    assert advice.followers == ["Alsvinn"]


def test_an_outside_slot_in_the_tractors_frame_needs_the_tractor_much_slower() -> None:
    # v(1 + λ/R) with λ = 7, R = 6: the slot moves 2.17 times as fast as the tractor.
    ratio = 1 + 7 / 6
    advice = driver_advice(2.2, [report(saturated=True, slot_speed_mps=2.2 * ratio)])
    assert advice is not None
    assert advice.target_speed_kmh == pytest.approx(2.5)  # 1.8 / 2.17 m/s = 2.99 km/h


def test_a_follower_far_behind_needs_room_to_catch_up() -> None:
    advice = driver_advice(1.9, [report(slot_error_m=3.0, slot_speed_mps=1.9)])
    assert advice is not None
    # 90 % of 2.0 m/s less 0.3 m/s to catch up: 1.5 m/s = 5.4 km/h, rounded down.
    assert advice.target_speed_kmh == 5.0
