import time

import pytest

from agents.clock import ManualClock, VirtualClock
from agents.protocol import iso_utc, parse_iso_utc


def test_virtual_time_runs_speedup_times_faster_than_real_time():
    clock = VirtualClock(speedup=50)
    start_real, start_virtual = time.monotonic(), clock.now()
    clock.sleep(2.5)  # 50 ms of real time
    elapsed_real = time.monotonic() - start_real
    elapsed_virtual = clock.now() - start_virtual
    assert elapsed_virtual == pytest.approx(elapsed_real * 50, rel=0.01)
    assert elapsed_virtual >= 2.5


def test_wall_time_is_not_accelerated():
    clock = VirtualClock(speedup=1000)
    assert abs(clock.wall() - time.time()) < 1.0


def test_a_speedup_must_be_positive():
    with pytest.raises(ValueError, match="speedup"):
        VirtualClock(speedup=0)


def test_a_manual_clock_moves_only_when_told():
    clock = ManualClock(start_s=10.0)
    assert clock.now() == 10.0
    clock.sleep(1.5)
    clock.advance(0.5)
    assert clock.now() == 12.0
    assert clock.wall() - clock.now() == pytest.approx(1_797_000_000.0 - 10.0)


def test_wire_times_are_iso_utc_with_milliseconds_both_ways():
    text = iso_utc(1_797_154_200.1234)
    assert text.endswith("Z") and text.count(".") == 1 and len(text.split(".")[1]) == 4
    assert parse_iso_utc(text) == pytest.approx(1_797_154_200.123, abs=1e-6)
    assert parse_iso_utc("2026-12-13T11:30:00+00:00") == parse_iso_utc("2026-12-13T11:30:00.000Z")
