"""The leader's clock minus ours, from the subscribe/pose exchange (NTP's four times)."""

import logging

import pytest

from agents.clock_offset import ClockOffset


def exchange(offset_s: float, up_s: float, down_s: float, t1: float = 1000.0, hold_s: float = 0.04):
    """Four times of one exchange with the leader's clock `offset_s` ahead of ours."""
    t2 = t1 + up_s + offset_s
    t3 = t2 + hold_s
    t4 = t3 - offset_s + down_s
    return t1, t2, t3, t4


def test_equal_legs_give_the_offset_exactly():
    clock = ClockOffset()
    clock.add(*exchange(0.35, 0.1, 0.1))
    assert clock.offset_s == pytest.approx(0.35, abs=1e-9) and clock.settled


def test_unequal_legs_cost_half_their_difference_and_the_median_settles_it():
    clock = ClockOffset()
    clock.add(*exchange(-0.2, 0.13, 0.07))
    assert clock.offset_s == pytest.approx(-0.2 + 0.03, abs=1e-9)
    for k in range(10):  # symmetric jitter around a true offset of -0.2 s
        up, down = (0.12, 0.08) if k % 2 else (0.08, 0.12)
        clock.add(*exchange(-0.2, up, down, t1=1001.0 + k))
    assert clock.offset_s == pytest.approx(-0.2, abs=0.021)


def test_one_slow_datagram_does_not_move_the_estimate():
    clock = ClockOffset()
    for k in range(8):
        clock.add(*exchange(0.5, 0.1, 0.1, t1=1000.0 + k))
    clock.add(*exchange(0.5, 0.1, 0.9, t1=1010.0))  # stuck in a queue on the way back
    assert clock.offset_s == pytest.approx(0.5, abs=1e-9)


def test_a_jump_of_more_than_a_second_is_logged_and_not_applied_until_confirmed(caplog):
    clock = ClockOffset("Arvaker")
    for k in range(5):
        clock.add(*exchange(0.1, 0.05, 0.05, t1=1000.0 + k))
    with caplog.at_level(logging.WARNING, logger="agents.clock_offset"):
        clock.add(*exchange(2.6, 0.05, 0.05, t1=1010.0))  # the leader's clock was stepped
        assert clock.offset_s == pytest.approx(0.1) and not clock.settled
        assert "jumped by 2.50 s" in caplog.text and clock.jumps == 1
        clock.add(*exchange(2.6, 0.06, 0.04, t1=1011.0))
        assert clock.offset_s == pytest.approx(0.1)  # two agreeing samples are not enough
        clock.add(*exchange(2.6, 0.04, 0.06, t1=1012.0))
    assert clock.offset_s == pytest.approx(2.6, abs=0.02) and clock.settled
    assert "re-estimated" in caplog.text


def test_a_single_wild_sample_is_forgotten_when_the_old_offset_shows_again():
    clock = ClockOffset()
    for k in range(4):
        clock.add(*exchange(0.1, 0.05, 0.05, t1=1000.0 + k))
    clock.add(*exchange(-5.0, 0.05, 0.05, t1=1005.0))
    assert not clock.settled
    clock.add(*exchange(0.1, 0.05, 0.05, t1=1006.0))
    assert clock.settled and clock.offset_s == pytest.approx(0.1)


def test_impossible_exchanges_are_not_used():
    clock = ClockOffset()
    t1, t2, t3, t4 = exchange(0.0, 0.05, 0.05)
    clock.add(t1, t2, t3, t1 - 1.0)  # received before it was asked for
    clock.add(t1, t2, t3, t4 + 5.0)  # a 5 s round trip says nothing
    assert clock.offset_s is None and clock.rejected == 2
