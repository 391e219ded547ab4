"""Garbage on the vehicle network: dropped and counted; the agent keeps working."""

import json
import os
import random
import socket
import time

import pytest

from agents.fleet import free_udp_port
from agents.m2m import M2MSocket
from tests.agents.fake_server import FakeFleetServer
from tests.integration.conftest import AgentProcess, wait_until

pytestmark = pytest.mark.integration


def garbage(rng: random.Random) -> list[bytes]:
    header = {"v": 1, "from": "x", "seq": 1, "t": 1.0}
    junk = [
        b"",
        b"\x00",
        b"{",
        b"null",
        b"[]",
        b'"text"',
        b"1e309",
        os.urandom(60_000),
        json.dumps({**header, "v": 2, "type": "pose"}).encode(),
        json.dumps({**header, "type": "self_destruct"}).encode(),
        json.dumps({**header, "type": "pose", "lat": "north"}).encode(),
        json.dumps({**header, "type": "plug_request"}).encode(),  # no request_id
        json.dumps({**header, "type": "busy", "queue_position": "first"}).encode(),
        b'{"v": 1, "type": "pose", "from": "x", "seq": 1, "t": NaN}',
        json.dumps({**header, "seq": True, "type": "subscribe"}).encode(),
        '{"v": 1, "type": "subscribe", "from": "\u2603", "seq": -1}'.encode(),
    ]
    junk += [os.urandom(rng.randint(1, 1400)) for _ in range(200)]
    return junk


def test_garbage_datagrams_leave_the_agent_running_and_answering(tmp_path):
    server = FakeFleetServer().start()
    port = free_udp_port()
    station = AgentProcess(
        tmp_path,
        server.url,
        server.key,
        "charger",
        "ACS",
        "--m2m-port",
        str(port),
        "--speedup",
        "5",
    )
    spray = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot = M2MSocket("Alsvinn")
    try:
        wait_until(lambda: station.stats().get("posts_ok"), 15, "the station's first report")
        datagrams = garbage(random.Random(1))
        for data in datagrams:
            spray.sendto(data, ("127.0.0.1", port))
            time.sleep(0.001)
        wait_until(
            lambda: sum(station.stats().get("m2m_dropped", {}).values()) >= len(datagrams),
            10,
            "every datagram counted",
        )
        stats = station.stats()
        assert sum(stats["m2m_dropped"].values()) == len(datagrams)
        assert stats["crashes"] == 0 and station.alive()

        robot.send(("127.0.0.1", port), "plug_request", request_id="after-the-storm")
        answers = wait_until(lambda: robot.poll(), 5, "an answer to a real request")
        assert answers[0].type == "busy" and answers[0].body["request_id"] == "after-the-storm"
        reports_before = len(server.reports)
        wait_until(lambda: len(server.reports) > reports_before + 2, 5, "reports go on")
        assert server.latest_sample()["extras"]["m2m_dropped"] == len(datagrams)
    finally:
        spray.close()
        robot.close()
        assert station.stop() == 0
        server.go_away()
