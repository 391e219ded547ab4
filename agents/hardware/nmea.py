"""A real GNSS receiver: NMEA 0183 (GGA, RMC, VTG, HDT) from serial, TCP or UDP.

For the manned tractor and for robots without ROS. Sentences are parsed with
pynmeagps. The fix quality is checked on every read: only an RTK fixed
solution (GGA quality 4) that is fresh may steer; a float, plain GNSS, absent
or stale fix is reported with its quality and `usable_for_control` False.

Sources, as URLs:
  tcp://HOST:PORT       connect to a receiver or NTRIP caster's NMEA output
  udp://HOST:PORT       listen for NMEA datagrams on that address
  serial:///dev/ttyUSB0 read a serial device (set its baud rate with stty first)
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable, Iterator
from urllib.parse import urlparse

from pynmeagps import NMEAReader

from agents.hardware.interface import (
    FIX_FLOAT,
    FIX_GNSS,
    FIX_NONE,
    FIX_RTK,
    FIX_STALE,
    NO_FIX,
    Fix,
)

log = logging.getLogger(__name__)

KNOTS_TO_MPS = 0.514444
KMH_TO_MPS = 1.0 / 3.6
# GGA quality indicator -> our words. 4 is RTK fixed, 5 RTK float.
GGA_QUALITY = {0: FIX_NONE, 1: FIX_GNSS, 2: FIX_GNSS, 4: FIX_RTK, 5: FIX_FLOAT}
MIN_SPEED_FOR_COURSE_MPS = 0.3  # below this course over ground is noise


class NmeaState:
    """The latest fix assembled from a stream of sentences."""

    def __init__(self, now: Callable[[], float], stale_after_s: float = 1.0) -> None:
        self._now = now
        self.stale_after_s = stale_after_s
        self._lock = threading.Lock()
        self.lat: float | None = None
        self.lon: float | None = None
        self.quality = FIX_NONE
        self.position_t: float | None = None
        self.true_heading_deg: float | None = None
        self.heading_t: float | None = None
        self.course_deg: float | None = None
        self.speed_mps: float | None = None
        self.sentences = 0
        self.rejected = 0

    def feed_line(self, line: bytes) -> None:
        """Parse one sentence; bad checksums and unknown sentences are counted."""
        line = line.strip()
        if not line.startswith(b"$"):
            return
        try:
            msg = NMEAReader.parse(line)
        except Exception:  # pynmeagps raises several types; all mean "bad sentence"
            self.rejected += 1
            return
        with self._lock:
            self.sentences += 1
            handler = getattr(self, f"_on_{msg.msgID.lower()}", None)
            if handler is not None:
                handler(msg)

    def _on_gga(self, msg: object) -> None:
        quality = int(getattr(msg, "quality", 0) or 0)
        self.quality = GGA_QUALITY.get(quality, FIX_GNSS)
        lat, lon = getattr(msg, "lat", ""), getattr(msg, "lon", "")
        if quality and lat != "" and lon != "":
            self.lat, self.lon = float(lat), float(lon)
            self.position_t = self._now()

    def _on_rmc(self, msg: object) -> None:
        if getattr(msg, "status", "V") != "A":
            return
        self._set_motion(getattr(msg, "spd", ""), getattr(msg, "cog", ""), KNOTS_TO_MPS)

    def _on_vtg(self, msg: object) -> None:
        self._set_motion(getattr(msg, "sogk", ""), getattr(msg, "cogt", ""), KMH_TO_MPS)

    def _on_hdt(self, msg: object) -> None:
        heading = getattr(msg, "headingT", "")
        if heading != "":
            self.true_heading_deg = float(heading) % 360.0
            self.heading_t = self._now()

    def _set_motion(self, speed: object, course: object, to_mps: float) -> None:
        if speed != "":
            self.speed_mps = float(speed) * to_mps  # type: ignore[arg-type]
        if course != "":
            self.course_deg = float(course) % 360.0  # type: ignore[arg-type]

    def fix(self) -> Fix:
        with self._lock:
            if self.position_t is None or self.lat is None:
                return NO_FIX
            age_s = self._now() - self.position_t
            quality = FIX_STALE if age_s > self.stale_after_s else self.quality
            return Fix(self.lat, self.lon, self._heading(), self.speed_mps, quality, age_s)

    def _heading(self) -> float | None:
        """True heading (HDT) when fresh, else course over ground when moving."""
        if self.heading_t is not None and self._now() - self.heading_t <= self.stale_after_s:
            return self.true_heading_deg
        if self.speed_mps is not None and self.speed_mps >= MIN_SPEED_FOR_COURSE_MPS:
            return self.course_deg
        return None


class NmeaGnss:
    """A pose source reading NMEA from a URL in a background thread."""

    def __init__(
        self, url: str, now: Callable[[], float] = time.monotonic, stale_after_s: float = 1.0
    ) -> None:
        self.url = url
        self.state = NmeaState(now, stale_after_s)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="nmea", daemon=True)

    def start(self) -> NmeaGnss:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def fix(self) -> Fix:
        return self.state.fix()

    def _run(self) -> None:
        # A receiver that goes away comes back: reconnect after a short pause.
        while not self._stop.is_set():
            try:
                for line in self._lines():
                    self.state.feed_line(line)
                    if self._stop.is_set():
                        return
            except OSError as exc:
                log.warning("NMEA source %s: %s; retrying", self.url, exc)
            self._stop.wait(1.0)

    def _lines(self) -> Iterator[bytes]:
        parsed = urlparse(self.url)
        if parsed.scheme == "tcp":
            yield from self._tcp_lines(parsed.hostname or "127.0.0.1", parsed.port or 0)
        elif parsed.scheme == "udp":
            yield from self._udp_lines(parsed.hostname or "0.0.0.0", parsed.port or 0)
        elif parsed.scheme in ("serial", "file", ""):
            yield from self._device_lines(parsed.path)
        else:
            raise ValueError(f"unknown NMEA source {self.url!r}")

    def _tcp_lines(self, host: str, port: int) -> Iterator[bytes]:
        with socket.create_connection((host, port), timeout=5.0) as sock:
            sock.settimeout(0.5)
            buffer = b""
            while not self._stop.is_set():
                try:
                    data = sock.recv(4096)
                except TimeoutError:
                    continue
                if not data:
                    return
                buffer += data
                *lines, buffer = buffer.split(b"\n")
                yield from lines

    def _udp_lines(self, host: str, port: int) -> Iterator[bytes]:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind((host, port))
            sock.settimeout(0.5)
            self.bound_port = sock.getsockname()[1]
            while not self._stop.is_set():
                try:
                    data = sock.recv(65535)
                except TimeoutError:
                    continue
                yield from data.split(b"\n")

    def _device_lines(self, path: str) -> Iterator[bytes]:
        with open(path, "rb", buffering=0) as device:
            while not self._stop.is_set():
                line = device.readline()
                if not line:
                    return
                yield line
