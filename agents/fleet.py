"""Run the simulated fleet of a farm: one agent process per vehicle in the keys file.

The keys file is what `manage.py seed_demo --keys-file PATH` writes:
`{vehicle name: key}`. Each vehicle's kind and start pose come from
`--kinds` or, for the demo farm's names, from agents.demo_farm. Every agent
is its own process (a crash or a hang in one cannot stop the others); an
agent that dies is restarted with the same on-disk buffer, so its samples
still arrive. Ctrl-C (or SIGTERM) stops them all cleanly.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from agents import demo_farm
from agents.cli import KINDS

log = logging.getLogger("agents.fleet")

RESTART_AFTER_S = 2.0
DEMO_CHARGE_RATE = 0.5  # percent per virtual second


@dataclass
class VehiclePlan:
    name: str
    kind: str
    key: str
    lat: float
    lon: float
    heading_deg: float
    m2m_port: int
    extra_args: list[str] = field(default_factory=list)


def add_fleet_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--server", required=True)
    parser.add_argument("--keys-file", required=True, help="JSON {vehicle name: key}")
    parser.add_argument("--speedup", type=float, default=1.0)
    parser.add_argument(
        "--kinds", default="", help="NAME=KIND,... (robot, tractor, charger); demo names built in"
    )
    parser.add_argument(
        "--buffer-dir", default=os.path.join(os.environ.get("FLEET_VAR_DIR", "var"), "agents")
    )
    parser.add_argument("--log-level", default="INFO")


def parse_kinds(text: str) -> dict[str, str]:
    kinds: dict[str, str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, _, kind = item.partition("=")
        if kind not in KINDS:
            raise SystemExit(f"--kinds: {item!r}: the kind must be one of {', '.join(KINDS)}")
        kinds[name.strip()] = kind
    return kinds


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def plan_fleet(keys: dict[str, str], kinds: dict[str, str]) -> list[VehiclePlan]:
    plans: list[VehiclePlan] = []
    for index, (name, key) in enumerate(sorted(keys.items())):
        demo = demo_farm.VEHICLES.get(name)
        kind = kinds.get(name) or (demo[0] if demo else None)
        if kind is None:
            log.warning(
                "%s: no kind known (use --kinds %s=robot|tractor|charger); skipped", name, name
            )
            continue
        east_m, north_m = demo[2] if demo else (0.0, -10.0 * (index + 1))
        lat, lon = demo_farm.latlon(east_m, north_m)
        heading = demo[3] if demo else 90.0
        plans.append(VehiclePlan(name, kind, key, lat, lon, heading, free_udp_port()))
    _introduce_station(plans)
    return plans


def _introduce_station(plans: list[VehiclePlan]) -> None:
    """Robots learn where the charging station stands and how to reach it."""
    station = next((p for p in plans if p.kind == "charger"), None)
    if station is None:
        return
    for plan in plans:
        if plan.kind == "robot":
            plan.extra_args += [
                "--station-name",
                station.name,
                "--station-lat",
                str(station.lat),
                "--station-lon",
                str(station.lon),
                "--station-m2m",
                f"127.0.0.1:{station.m2m_port}",
            ]


def agent_command(plan: VehiclePlan, args: argparse.Namespace) -> list[str]:
    buffer = Path(args.buffer_dir) / f"{plan.name}.sqlite3"
    return [
        sys.executable,
        "-m",
        "agents",
        "run",
        "--server",
        args.server,
        "--key",
        plan.key,
        "--kind",
        plan.kind,
        "--name",
        plan.name,
        "--lat",
        str(plan.lat),
        "--lon",
        str(plan.lon),
        "--heading",
        str(plan.heading_deg),
        "--speedup",
        str(args.speedup),
        "--buffer",
        str(buffer),
        "--m2m-port",
        str(plan.m2m_port),
        "--charge-rate",
        str(DEMO_CHARGE_RATE),
        "--log-level",
        args.log_level,
        *plan.extra_args,
    ]


class Supervisor:
    """Starts every agent, restarts one that dies, stops them all on request."""

    def __init__(self, commands: dict[str, list[str]]) -> None:
        self.commands = commands
        self.children: dict[str, subprocess.Popen[bytes]] = {}
        self.restarts: dict[str, int] = dict.fromkeys(commands, 0)

    def start_all(self) -> None:
        for name in self.commands:
            self._start(name)

    def _start(self, name: str) -> None:
        self.children[name] = subprocess.Popen(self.commands[name])
        log.info("%s: agent started (pid %d)", name, self.children[name].pid)

    def watch(self, stop: threading.Event) -> None:
        while not stop.wait(0.5):
            for name, child in list(self.children.items()):
                if child.poll() is not None and not stop.is_set():
                    log.warning(
                        "%s: agent exited with %s; restarting in %.0f s",
                        name,
                        child.returncode,
                        RESTART_AFTER_S,
                    )
                    if stop.wait(RESTART_AFTER_S):
                        return
                    self.restarts[name] += 1
                    self._start(name)

    def stop_all(self, timeout_s: float = 10.0) -> None:
        for child in self.children.values():
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for name, child in self.children.items():
            try:
                child.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s: agent did not stop; killing it", name)
                child.kill()
                child.wait()


def run_fleet(args: argparse.Namespace) -> int:
    keys = json.loads(Path(args.keys_file).read_text())
    plans = plan_fleet(keys, parse_kinds(args.kinds))
    if not plans:
        raise SystemExit(f"no vehicle of {args.keys_file} has a known kind")
    Path(args.buffer_dir).mkdir(parents=True, exist_ok=True)
    supervisor = Supervisor({p.name: agent_command(p, args) for p in plans})
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    supervisor.start_all()
    log.info("fleet: %s", ", ".join(f"{p.name} ({p.kind})" for p in plans))
    try:
        supervisor.watch(stop)
    finally:
        supervisor.stop_all()
    return 0
