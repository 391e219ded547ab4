"""Bad samples never block a vehicle's link, against the real server in a real process:
samples an earlier run left in the on-disk buffer (one with a NaN the agent cannot
encode, ones the server refuses) are set aside with their reasons, the farmer hears of
them as an event, and every good sample behind them is stored."""

import json
import sqlite3
import time
from datetime import UTC, datetime

import pytest

from agents.link import SampleBuffer
from tests.integration.conftest import AgentProcess, wait_until

pytestmark = pytest.mark.integration
EARLIER = "boot-earlier-run"


def earlier_sample(seq: int, **extras) -> dict:
    now = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    return {
        "seq": seq,
        "t": now,
        "lat": 60.8707,
        "lon": 10.6108,
        "heading": 0.0,
        "speed": 0.0,
        "battery": 70.0,
        "state": "idle",
        "extras": {"n": seq, **extras},
    }


def poisoned_buffer(path) -> None:
    """The buffer as an older agent left it: Python's json wrote the NaN."""
    deep: dict = {}
    for _ in range(20):
        deep = {"a": deep}
    bad = {
        2: earlier_sample(2, slot_error_m=float("nan")),  # the agent cannot encode it
        3: earlier_sample(3, trace=deep),  # the server refuses: extras too deep
        5: earlier_sample(5) | {"t": "0001-01-01T00:00:00+01:00"},  # no such moment
    }
    SampleBuffer(str(path)).close()
    with sqlite3.connect(path) as db:
        for seq in range(8):
            body = json.dumps(bad.get(seq) or earlier_sample(seq))
            db.execute(
                "INSERT INTO sample (boot_id, seq, body) VALUES (?, ?, ?)", (EARLIER, seq, body)
            )


def test_bad_samples_left_in_the_buffer_are_set_aside_and_the_rest_are_stored(
    fleet_server, tmp_path
):
    buffer = tmp_path / "Arvaker-buffer.sqlite3"
    poisoned_buffer(buffer)
    started = time.monotonic()
    tractor = AgentProcess(
        tmp_path, fleet_server.url, fleet_server.keys["Arvaker"], "tractor", "Arvaker"
    )
    arvaker = fleet_server.vehicle_id("Arvaker")
    try:
        stored = wait_until(
            lambda: (
                [
                    row[0]
                    for row in fleet_server.query(
                        "SELECT seq FROM vehicles_telemetrysample"
                        " WHERE vehicle_id = ? AND boot_id = ? ORDER BY seq",
                        arvaker,
                        EARLIER,
                    )
                ]
                == [0, 1, 4, 6, 7]
            ),
            30,
            f"the good samples of the earlier run; agent log:\n{tractor.log_tail()}",
        )
        assert stored
        boot_id = wait_until(lambda: tractor.stats().get("boot_id"), 10, "the agent's stats")
        wait_until(
            lambda: (
                fleet_server.query(
                    "SELECT COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ?"
                    " AND boot_id = ?",
                    arvaker,
                    boot_id,
                )[0][0]
                >= 3
            ),
            20,
            "this run's own samples flow on",
        )
        print(
            f"\nthe earlier run's good samples and this run's own stored after "
            f"{time.monotonic() - started:.1f} s"
        )
        events = wait_until(
            lambda: fleet_server.query(
                "SELECT message FROM vehicles_event WHERE vehicle_id = ? AND kind = ?",
                arvaker,
                "samples_set_aside",
            ),
            20,
            "the farmer hears of the set-aside samples",
        )
        told = " ".join(message for (message,) in events)
        assert all(f"seq {seq}" in told for seq in (2, 3, 5)), told
        # The agent writes its stats file on its own beat, after the events are sent.
        wait_until(
            lambda: tractor.stats().get("set_aside") == 3, 20, "the agent counts three set aside"
        )
        assert tractor.alive()
    finally:
        assert tractor.stop() == 0
    kept = SampleBuffer(str(buffer)).set_aside_samples()
    reasons = {row["seq"]: row["reason"] for row in kept}
    assert set(reasons) == {2, 3, 5}
    assert "slot_error_m" in reasons[2] and "extras" in reasons[3] and "t:" in reasons[5]
