"""A ROS robot joins the fleet: a real ROS master, the simulated ROS robot node, the
adapter and the fleet server, each its own process.

The ROS processes run under the system Python, where Debian's python3-rospy lives
(the suite's virtualenv cannot import it), with the repository on PYTHONPATH.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from agents import demo_farm
from agents.geo import distance_m
from tests.integration.conftest import (
    REPO,
    free_tcp_port,
    import_route,
    route_file,
    wait_until,
)

pytestmark = [pytest.mark.integration, pytest.mark.ros]

SYSTEM_PYTHON = "/usr/bin/python3"
ROS_DEBS = (
    "python3-rospy python3-rosmaster python3-geometry-msgs python3-sensor-msgs python3-nav-msgs"
)
AGENT_DEBS = "python3-numpy python3-pyproj python3-shapely"
CONFIG = REPO / "agents" / "ros" / "example.toml"
START_M = (20.0, 15.0)  # the demo robot's start, heading east
ROUTE_M = [(30.0, 15.0), (45.0, 15.0), (45.0, 25.0)]  # 35 m


def what_is_missing() -> str:
    """'' when ROS 1 and the agent's packages import under the system Python."""
    if not (Path(SYSTEM_PYTHON).exists() and shutil.which("rosmaster")):
        return f"ROS 1 is not installed: apt-get install {ROS_DEBS}"
    probes = (
        ("rospy, geometry_msgs.msg, sensor_msgs.msg, nav_msgs.msg", ROS_DEBS),
        ("numpy, pyproj, shapely", AGENT_DEBS),
    )
    for modules, debs in probes:
        probe = subprocess.run([SYSTEM_PYTHON, "-c", f"import {modules}"], capture_output=True)
        if probe.returncode != 0:
            return f"the system Python cannot import {modules}: apt-get install {debs}"
    return ""


@pytest.fixture(scope="module")
def ros_installed() -> None:
    missing = what_is_missing()
    if missing and os.environ.get("FLEET_REQUIRE_SERVICES") == "1":
        pytest.fail(f"FLEET_REQUIRE_SERVICES=1 but {missing}")
    if missing:
        pytest.skip(missing)


@dataclass
class RosWorld:
    """rosmaster on a free port and the processes that talk through it."""

    workdir: Path
    port: int = field(default_factory=free_tcp_port)
    processes: list[tuple[str, subprocess.Popen[bytes]]] = field(default_factory=list)

    def env(self) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONHOME")}
        env.update(
            PYTHONPATH=str(REPO),
            PYTHONUNBUFFERED="1",
            ROS_MASTER_URI=f"http://127.0.0.1:{self.port}",
            ROS_IP="127.0.0.1",
            ROS_HOME=str(self.workdir / "ros"),
            ROS_LOG_DIR=str(self.workdir / "ros" / "log"),
        )
        return env

    def start(self, name: str, *command: str) -> subprocess.Popen[bytes]:
        log = (self.workdir / f"{name}.log").open("ab")
        process = subprocess.Popen(command, cwd=REPO, env=self.env(), stdout=log, stderr=log)
        self.processes.append((name, process))
        return process

    def start_master(self) -> None:
        self.start("rosmaster", "rosmaster", "--core", "-p", str(self.port))
        wait_until(self._master_answers, 15, "rosmaster to listen", every_s=0.1)

    def _master_answers(self) -> bool:
        with socket.socket() as probe:
            return probe.connect_ex(("127.0.0.1", self.port)) == 0

    def log(self, name: str) -> str:
        path = self.workdir / f"{name}.log"
        return path.read_text(errors="replace")[-3000:] if path.exists() else ""

    def stop_all(self) -> None:
        """The nodes together (each leaves cleanly on SIGINT), then the master (SIGTERM)."""
        nodes = [p for name, p in self.processes if name != "rosmaster"]
        masters = [p for name, p in self.processes if name == "rosmaster"]
        for group, sig in ((nodes, signal.SIGINT), (masters, signal.SIGTERM)):
            for process in group:
                if process.poll() is None:
                    process.send_signal(sig)
            for process in group:
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()


@pytest.fixture
def ros(ros_installed: None, tmp_path: Path) -> Iterator[RosWorld]:
    world = RosWorld(tmp_path)
    world.start_master()
    try:
        yield world
    finally:
        world.stop_all()


def sim_log(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def zero_velocity_latency_s(
    entries: list[dict[str, Any]], began: str, ended: str
) -> tuple[float, int]:
    """Seconds from event `began` to the first zero Twist, and how many stayed zero
    until event `ended`."""
    start = next(e["t"] for e in entries if e.get("event") == began)
    end = next((e["t"] for e in entries if e.get("event") == ended), float("inf"))
    before = [e["cmd"] for e in entries if "cmd" in e and e["t"] < start]
    assert before and before[-1][0] > 0.3, f"the robot was not driving at {began}: {before[-3:]}"
    held = [e for e in entries if "cmd" in e and start <= e["t"] < end]
    first_zero = next(i for i, e in enumerate(held) if e["cmd"] == [0.0, 0.0])
    after = held[first_zero:]
    assert all(e["cmd"] == [0.0, 0.0] for e in after), f"a non-zero Twist after {began}"
    return held[first_zero]["t"] - start, len(after)


def test_a_ros_robot_follows_waypoints_and_holds_when_its_sensors_fall_silent(
    fleet_server, ros, tmp_path
):
    log_path = tmp_path / "sim-twists.jsonl"
    lat, lon = demo_farm.latlon(*START_M)
    sim = ros.start(
        "sim", SYSTEM_PYTHON, "-m", "agents.ros", "sim-robot", "--config", str(CONFIG),
        "--lat", str(lat), "--lon", str(lon), "--heading", "90", "--log", str(log_path),
    )  # fmt: skip
    key_file = tmp_path / "alsvinn.key"
    key_file.write_text(fleet_server.keys["Alsvinn"] + "\n")
    ros.start(
        "adapter", SYSTEM_PYTHON, "-m", "agents.ros", "adapter", "--config", str(CONFIG),
        "--server", fleet_server.url, "--key-file", str(key_file), "--name", "Alsvinn",
        "--stats-file", str(tmp_path / "adapter-stats.json"),
    )  # fmt: skip
    alsvinn = fleet_server.vehicle_id("Alsvinn")
    farmer = fleet_server.farmer()

    def vehicle() -> dict[str, Any]:
        return dict(farmer.get(f"/api/v1/vehicles/{alsvinn}/").json())

    wait_until(
        lambda: vehicle()["lat"] is not None and vehicle()["state"] == "idle",
        20,
        f"the ROS robot's first report; adapter log:\n{ros.log('adapter')}",
    )
    route = [demo_farm.latlon(*p) for p in ROUTE_M]
    route_id = import_route(fleet_server, route_file(tmp_path, "ros-lap", route), "ros-lap")
    task = farmer.command(alsvinn, "follow_waypoints", route_id=route_id)

    def under_way() -> bool:
        return vehicle()["state"] == "following_waypoints" and (vehicle()["speed"] or 0) > 1.0

    wait_until(under_way, 15, f"the robot under way; adapter log:\n{ros.log('adapter')}")

    sim.send_signal(signal.SIGUSR1)  # the robot's drivers fall silent
    muted = time.monotonic()
    wait_until(lambda: vehicle()["state"] == "holding", 5, "the server to show holding", 0.05)
    server_holding_s = time.monotonic() - muted
    time.sleep(1.0)  # silent a while longer: every Twist meanwhile must be zero
    latency_s, zeros = zero_velocity_latency_s(sim_log(log_path), "muted", "unmuted")
    assert latency_s < 1.0
    assert zeros >= 15  # ~20 Hz for more than a second
    assert vehicle()["extras"].get("reason") == "no_rtk_fix"
    sim.send_signal(signal.SIGUSR2)  # the drivers are back: the robot carries on by itself
    wait_until(under_way, 10, f"the robot under way again; adapter log:\n{ros.log('adapter')}")

    sim.send_signal(signal.SIGHUP)  # the GNSS driver loses its fix: NaN positions
    wait_until(lambda: vehicle()["state"] == "holding", 5, "holding on NaN fixes", 0.05)
    time.sleep(1.0)
    assert vehicle()["extras"]["fix"] == "stale"  # the NaN fixes were dropped, never used
    sim.send_signal(signal.SIGHUP)  # RTK is back
    nan_latency_s, _ = zero_velocity_latency_s(sim_log(log_path), "nan_fix", "good_fix")
    assert nan_latency_s < 1.0
    final = wait_until(
        lambda: (t := farmer.task(task["id"]))["state"] in ("succeeded", "failed") and t,
        40,
        f"the task's end; adapter log:\n{ros.log('adapter')}",
    )
    assert final["state"] == "succeeded", final

    track = farmer.get(f"/api/v1/vehicles/{alsvinn}/track/").json()
    assert len(track) >= 60  # 5 Hz over the ~20 s lap
    for lat, lon in route:  # the stored track passes every waypoint
        assert min(distance_m(p["lat"], p["lon"], lat, lon) for p in track) < 1.5
    states = dict(
        fleet_server.query(
            "SELECT state, COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ? "
            "GROUP BY state",
            alsvinn,
        )
    )
    assert states.get("holding", 0) >= 2 and states.get("following_waypoints", 0) >= 60
    # No NaN fix was ever used or stored: every stored point is on the farm, near the lap.
    assert all(distance_m(p["lat"], p["lon"], *route[0]) < 60 for p in track)
    print(
        f"\nROS robot: zero velocity {latency_s * 1000:.0f} ms after the sensors fell silent "
        f"({nan_latency_s * 1000:.0f} ms after the fix turned NaN), server showed holding "
        f"after {server_holding_s:.2f} s; track {len(track)} points, samples by state {states}"
    )
