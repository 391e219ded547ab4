"""The real GNSS input, fed recorded sentences over real local sockets."""

import os
import socket
import threading
import time
import tty

import pytest
from pynmeagps import GET, NMEAMessage

from agents.clock import ManualClock
from agents.hardware.interface import FIX_FLOAT, FIX_NONE, FIX_RTK, FIX_STALE
from agents.hardware.nmea import NmeaGnss, NmeaState
from tests.waiting import wait_until


def gga(quality: int, lat: float = 60.8707, lon: float = 10.6108) -> bytes:
    return NMEAMessage(
        "GN", "GGA", GET, lat=lat, lon=lon, quality=quality, numSV=14, HDOP=0.6, alt=250.0
    ).serialize()


def hdt(heading: float) -> bytes:
    return NMEAMessage("GN", "HDT", GET, headingT=heading).serialize()


def rmc(knots: float, course: float) -> bytes:
    return NMEAMessage(
        "GN", "RMC", GET, status="A", lat=60.8707, lon=10.6108, spd=knots, cog=course
    ).serialize()


def vtg(kmh: float, course: float) -> bytes:
    return NMEAMessage("GN", "VTG", GET, cogt=course, sogk=kmh).serialize()


RECORDING = [gga(4), hdt(87.5), vtg(6.0, 88.0), rmc(3.24, 88.0)]


def test_an_rtk_fixed_solution_is_usable_for_control():
    clock = ManualClock()
    state = NmeaState(clock.now)
    for line in RECORDING:
        state.feed_line(line)
    fix = state.fix()
    assert fix.quality == FIX_RTK and fix.usable_for_control
    assert fix.lat == pytest.approx(60.8707) and fix.lon == pytest.approx(10.6108)
    assert fix.heading_deg == pytest.approx(87.5)
    assert fix.speed_mps == pytest.approx(3.24 * 0.514444)


@pytest.mark.parametrize("quality, expected", [(5, FIX_FLOAT), (1, "gnss"), (2, "gnss")])
def test_anything_but_rtk_fixed_is_reported_but_never_used(quality, expected):
    state = NmeaState(ManualClock().now)
    state.feed_line(gga(quality))
    state.feed_line(hdt(10.0))
    fix = state.fix()
    assert fix.quality == expected and not fix.usable_for_control
    assert fix.lat is not None  # still reported


def test_a_fix_older_than_the_stale_limit_is_stale():
    clock = ManualClock()
    state = NmeaState(clock.now, stale_after_s=1.0)
    state.feed_line(gga(4))
    state.feed_line(hdt(10.0))
    clock.advance(1.5)
    fix = state.fix()
    assert fix.quality == FIX_STALE and not fix.usable_for_control
    assert fix.age_s == pytest.approx(1.5)


def test_no_fix_at_all_until_a_position_arrives():
    state = NmeaState(ManualClock().now)
    state.feed_line(gga(0))
    assert state.fix().quality == FIX_NONE and state.fix().lat is None


def test_without_true_heading_course_over_ground_is_used_only_when_moving():
    state = NmeaState(ManualClock().now)
    state.feed_line(gga(4))
    state.feed_line(vtg(0.2, 45.0))
    assert state.fix().heading_deg is None and not state.fix().usable_for_control
    state.feed_line(vtg(6.0, 45.0))
    assert state.fix().heading_deg == pytest.approx(45.0)


def test_bad_checksums_and_noise_are_counted_not_fatal():
    state = NmeaState(ManualClock().now)
    broken = gga(4)[:-5] + b"*00\r\n"
    for line in (broken, b"garbage", b"$GNXXX,1,2*00", b"\xff\xfe"):
        state.feed_line(line)
    assert state.rejected >= 1 and state.fix().quality == FIX_NONE


def test_sentences_streamed_over_tcp_give_a_fix():
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def stream() -> None:
        conn, _ = server.accept()
        with conn:
            try:
                for _ in range(30):
                    conn.sendall(b"".join(RECORDING))
                    time.sleep(0.02)
            except OSError:
                pass  # the reader hung up once it had its fix

    threading.Thread(target=stream, daemon=True).start()
    gnss = NmeaGnss(f"tcp://127.0.0.1:{port}").start()
    try:
        wait_until(lambda: gnss.fix().usable_for_control)
        assert gnss.fix().heading_deg == pytest.approx(87.5)
    finally:
        gnss.close()
        server.close()


def test_sentences_streamed_over_udp_give_a_fix_and_go_stale_when_they_stop():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    gnss = NmeaGnss(f"udp://127.0.0.1:{port}", stale_after_s=0.3).start()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:

        def send_burst() -> bool:
            sender.sendto(b"".join(RECORDING), ("127.0.0.1", port))
            time.sleep(0.02)
            return gnss.fix().usable_for_control

        wait_until(send_burst)
        wait_until(lambda: gnss.fix().quality == FIX_STALE, timeout_s=3.0)
        assert not gnss.fix().usable_for_control
    finally:
        sender.close()
        gnss.close()


def test_sentences_from_a_serial_device_give_a_fix():
    master, slave = os.openpty()
    tty.setraw(slave)  # like a receiver's port after `stty raw`: bytes as they come
    gnss = NmeaGnss(f"serial://{os.ttyname(slave)}").start()
    try:

        def send_burst() -> bool:
            os.write(master, b"".join(RECORDING))
            time.sleep(0.02)
            return gnss.fix().usable_for_control

        wait_until(send_burst)
        assert gnss.fix().lat == pytest.approx(60.8707)
    finally:
        gnss.close()
        os.close(master)
        os.close(slave)
