"""Command line: run one agent, or the whole simulated fleet of a farm.

python -m agents run --server URL --key KEY --kind robot|tractor|charger
    [--name NAME] [--lat LAT --lon LON --heading DEG] [--speedup N]
    [--buffer PATH] [--m2m-port P] [--battery PCT] [--gnss URL]
    [--station-lat LAT --station-lon LON --station-m2m HOST:PORT]
python -m agents fleet --server URL --keys-file PATH [--speedup N]
    [--kinds NAME=KIND,...] [--buffer-dir DIR]
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from types import FrameType
from typing import TYPE_CHECKING, Any

from agents import demo_farm
from agents.behaviours.base import Behaviour
from agents.behaviours.common import StationInfo
from agents.behaviours.robot import RobotBehaviour
from agents.behaviours.runner import AgentRunner
from agents.clock import VirtualClock
from agents.control.kinematics import Limits
from agents.geo import UtmFrame
from agents.hardware.sim import BatteryModel, SimCamera, SimVehicle
from agents.link import Link, SampleBuffer
from agents.m2m import M2MSocket, parse_address

if TYPE_CHECKING:
    from agents.hardware.nmea import NmeaGnss

# Only what every kind needs is imported above: the NMEA reader (pynmeagps), the
# tractor and the charging station are imported where they are chosen, so a robot's
# process never holds them (docs/agents.md, "Footprint").

log = logging.getLogger("agents")

KINDS = ("robot", "tractor", "charger")
# The control step at real time: 50 ms (20 Hz), not 20 ms. What a robot steers by comes
# at 10 Hz (the leader's poses, a GNSS receiver's fixes), so 50 Hz mostly recomputed
# the same command, and the step is most of an agent's CPU: at 20 ms one robot took
# about 5 % of a core, its whole budget (BENCHMARKS.md, "Agent footprint"). 50 ms
# divides the 100 ms of a leader's pose stream and the 200 ms of the reports, so both
# keep their rates (40 ms would stretch the tractor's 10 Hz stream to 8.3 Hz), and it
# is the step already used up to 5x. The controllers and the simulator take dt (the
# simulator slices it to 20 ms), so the step changes how often they run, not what they
# do. The cost is latency: a pose is seen at most one step late and its staleness one
# step after the 1 s timeout, so a stale leader halts by about 1.1 s (the follower
# test's limit is 1.2 s), and a Stop in an answer waits up to 50 ms for the next step.
REAL_TIME_STEP_S = 0.05
CAMERA_EVERY_S = 5.0
# A tractor is not a robot: faster on the road, steered by a person.
# A Stop or a cancelled task brakes the simulated robot as a real one's brakes would
# (2 m/s²: 1.6 m from 2.5 m/s), not at the 0.8 m/s² it drives with.
ROBOT_HALT_DECEL_MPS2 = 2.0
TRACTOR_LIMITS = Limits(max_speed_mps=4.0, max_accel_mps2=0.8, max_yaw_rate_rps=0.8, lag_s=0.3)


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--server", required=True, help="the fleet server's base URL")
    parser.add_argument("--key", required=True, help="this vehicle's agent key")
    parser.add_argument("--kind", required=True, choices=KINDS)
    parser.add_argument("--name", help="the vehicle's name (m2m 'from'); default: the kind")
    parser.add_argument("--lat", type=float, default=demo_farm.YARD_LAT)
    parser.add_argument("--lon", type=float, default=demo_farm.YARD_LON)
    parser.add_argument(
        "--heading", type=float, default=90.0, help="true compass degrees (from true north)"
    )
    parser.add_argument("--speedup", type=float, default=1.0, help="virtual time factor")
    parser.add_argument(
        "--buffer", default=":memory:", help="SQLite file for samples waiting for the server"
    )
    parser.add_argument("--buffer-capacity", type=int, default=200_000)
    parser.add_argument("--m2m-host", default="127.0.0.1")
    parser.add_argument("--m2m-port", type=int, default=0, help="UDP port (0: any free one)")
    parser.add_argument(
        "--max-speed",
        type=float,
        default=demo_farm.ROBOT_MAX_SPEED_MPS,
        help="a simulated robot's top speed, m/s (match the server's record)",
    )
    parser.add_argument("--battery", type=float, default=100.0, help="start level, percent")
    parser.add_argument("--charge-rate", type=float, default=0.5, help="percent per second")
    parser.add_argument("--gnss", help="real NMEA input: tcp://H:P, udp://H:P, serial:///dev/X")
    parser.add_argument("--station-name", default="ACS")
    parser.add_argument("--station-lat", type=float)
    parser.add_argument("--station-lon", type=float)
    parser.add_argument("--station-m2m", help="HOST:PORT of the charging station")
    parser.add_argument("--stats-file", help="write counters here as JSON (for tests)")
    parser.add_argument("--log-level", default="INFO")


@dataclass
class Agent:
    runner: AgentRunner
    link: Link
    m2m: M2MSocket
    gnss: NmeaGnss | None = None

    def run(self, stop: threading.Event) -> None:
        self.link.start()
        try:
            self.runner.run(stop)
        finally:
            self.close()

    def close(self) -> None:
        self.link.close(flush_timeout_s=2.0)  # a last try to deliver what is buffered
        self.runner.write_stats()
        self.m2m.close()
        if self.gnss is not None:
            self.gnss.close()


def control_step_s(speedup: float) -> float:
    """The loop's fixed step in virtual seconds, by how fast virtual time runs."""
    # Up to 5x the real-time step; larger steps when racing through virtual time.
    return REAL_TIME_STEP_S if speedup <= 5 else 0.1


def build_agent(args: argparse.Namespace) -> Agent:
    name = args.name or args.kind
    clock = VirtualClock(args.speedup)
    m2m = M2MSocket(name, args.m2m_host, args.m2m_port, speedup=args.speedup)
    buffer = SampleBuffer(args.buffer, capacity=args.buffer_capacity)
    link = Link(
        args.server, args.key, clock, buffer=buffer, m2m_endpoint=m2m.endpoint, idle_interval_s=1.0
    )
    hardware, gnss = _hardware(args, name)
    behaviour = _behaviour(args, name, hardware, m2m, link, clock)
    tick_s = control_step_s(args.speedup)
    camera_every_s = CAMERA_EVERY_S * max(1.0, args.speedup / 2) if args.kind == "tractor" else None
    runner = AgentRunner(
        behaviour,
        link,
        m2m,
        clock,
        hardware=hardware,
        tick_s=tick_s,
        camera_every_s=camera_every_s,
        stats_path=args.stats_file,
    )
    log.info(
        "%s (%s) boot %s, m2m %s:%d, server %s, speedup %g",
        name,
        args.kind,
        link.boot_id,
        *m2m.address,
        args.server,
        args.speedup,
    )
    return Agent(runner, link, m2m, gnss)


class GnssOnly:
    """A vehicle whose only sensor here is a real GNSS receiver (and a placeholder camera)."""

    def __init__(self, gnss: NmeaGnss, name: str) -> None:
        self.pose = gnss
        self.drive = None
        self.battery = None
        self.camera = SimCamera(name)


def robot_limits(max_speed_mps: float) -> Limits:
    return Limits(max_speed_mps=max_speed_mps, halt_decel_mps2=ROBOT_HALT_DECEL_MPS2)


def _hardware(args: argparse.Namespace, name: str) -> tuple[Any, NmeaGnss | None]:
    if args.gnss:
        from agents.hardware.nmea import NmeaGnss

        gnss = NmeaGnss(args.gnss).start()
        return GnssOnly(gnss, name), gnss
    # The simulated robot's drive must allow what the server's speed limit allows,
    # or the follower saturates where its controller expects headroom.
    limits = TRACTOR_LIMITS if args.kind == "tractor" else robot_limits(args.max_speed)
    battery = BatteryModel(level=args.battery, charge_pct_per_s=args.charge_rate)
    return SimVehicle(name, args.lat, args.lon, args.heading, limits=limits, battery=battery), None


def _behaviour(
    args: argparse.Namespace,
    name: str,
    hardware: Any,
    m2m: M2MSocket,
    link: Link,
    clock: VirtualClock,
) -> Behaviour:
    frame = UtmFrame.around(args.lat, args.lon)
    if args.kind == "charger":
        from agents.behaviours.charger import ChargerBehaviour

        return ChargerBehaviour(name, m2m, link, clock.now, lat=args.lat, lon=args.lon)
    if args.kind == "tractor":
        from agents.behaviours.tractor import TractorBehaviour

        return TractorBehaviour(name, hardware, frame, m2m, clock.now, scripted=not args.gnss)
    if args.gnss:
        raise SystemExit(
            "a robot needs a drive as well as a pose: --gnss alone is for the manned tractor"
            " (give a robot a Hardware with NmeaGnss and its own Drive, or use agents.ros)"
        )
    station = None
    if args.station_lat is not None and args.station_lon is not None:
        address = parse_address(args.station_m2m) if args.station_m2m else None
        station = StationInfo(args.station_name, args.station_lat, args.station_lon, address)
    return RobotBehaviour(
        name, hardware, frame, m2m, link, clock.now, limits=hardware.limits, station=station
    )


def run_agent(args: argparse.Namespace) -> int:
    agent = build_agent(args)
    stop = threading.Event()
    install_stop_handlers(stop)
    agent.run(stop)
    log.info("%s stopped: %s", args.name or args.kind, agent.runner.stats())
    return 0


def install_stop_handlers(stop: threading.Event) -> None:
    """Ctrl-C and SIGTERM end the loop cleanly (the buffer is flushed, then closed)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m agents",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True)
    add_run_arguments(commands.add_parser("run", help="run one vehicle's agent"))
    from agents import fleet

    fleet.add_fleet_arguments(commands.add_parser("fleet", help="run the simulated fleet"))
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=getattr(logging, str(args.log_level).upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    if args.command == "run":
        return run_agent(args)
    return fleet.run_fleet(args)
