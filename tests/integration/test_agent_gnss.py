"""A tractor agent process with a real GNSS input: NMEA streamed over a local TCP socket."""

import socket
import threading
import time

import pytest
from pynmeagps import GET, NMEAMessage

from agents import demo_farm
from tests.agents.fake_server import FakeFleetServer
from tests.integration.conftest import AgentProcess, wait_until

pytestmark = pytest.mark.integration


class Receiver:
    """Plays a GNSS receiver's NMEA output: a tractor driving east at 6 km/h."""

    def __init__(self) -> None:
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.quality = 4
        self.running = threading.Event()
        self.running.set()
        self.closed = threading.Event()
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        conn, _ = self.server.accept()
        east_m = 0.0
        with conn:
            while not self.closed.is_set():
                if self.running.is_set():
                    east_m += 6.0 / 3.6 * 0.1
                    lat, lon = demo_farm.latlon(east_m, 40.0)
                    burst = b"".join(
                        [
                            NMEAMessage(
                                "GN",
                                "GGA",
                                GET,
                                lat=lat,
                                lon=lon,
                                quality=self.quality,
                                numSV=16,
                                HDOP=0.5,
                                alt=250.0,
                            ).serialize(),
                            NMEAMessage("GN", "HDT", GET, headingT=90.0).serialize(),
                            NMEAMessage("GN", "VTG", GET, cogt=90.0, sogk=6.0).serialize(),
                        ]
                    )
                    try:
                        conn.sendall(burst)
                    except OSError:
                        return
                time.sleep(0.1)

    def close(self) -> None:
        self.closed.set()
        self.server.close()


def test_a_tractor_reports_its_real_fix_and_its_quality(tmp_path):
    server = FakeFleetServer().start()
    receiver = Receiver()
    tractor = AgentProcess(
        tmp_path,
        server.url,
        server.key,
        "tractor",
        "Arvaker",
        "--gnss",
        f"tcp://127.0.0.1:{receiver.port}",
    )

    def latest():
        sample = server.latest_sample()
        return sample if sample and sample.get("lat") is not None else None

    try:
        sample = wait_until(
            lambda: (
                (s := latest()) and s["extras"]["fix"] == "rtk" and s["state"] == "driving" and s
            ),
            15,
            "an RTK fix reported",
        )
        assert sample["heading"] == pytest.approx(90.0)
        assert sample["speed"] == pytest.approx(6.0 / 3.6, abs=0.01)
        receiver.quality = 5  # RTK float: reported, never trusted
        wait_until(lambda: (s := latest()) and s["extras"]["fix"] == "float", 5, "float")
        receiver.running.clear()  # the receiver goes quiet
        wait_until(lambda: (s := latest()) and s["extras"]["fix"] == "stale", 5, "stale")
        assert tractor.alive()
    finally:
        assert tractor.stop() == 0
        receiver.close()
        server.go_away()
