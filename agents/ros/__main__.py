"""python -m agents.ros adapter|sim-robot|check-config ... (run under the system Python).

adapter      the robot's agent: ROS topics on one side, the fleet server on the other
             --server URL --key KEY|--key-file F --config FILE [--name NAME] [--m2m-host IP]
             [--m2m-port P] [--buffer PATH] [--station-lat/--station-lon/--station-m2m]
sim-robot    a simulated ROS robot on the config's topics, for tests and demos
             --config FILE [--lat --lon --heading] [--battery PCT] [--log FILE]
check-config FILE: print the config as the adapter reads it, or say what is wrong

ROS remappings may follow, the ROS way: /gps/fix:=/ublox/fix __name:=tractor_adapter
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from collections.abc import Sequence

from agents import demo_farm
from agents.ros.config import ConfigError, RosConfig, load_config


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(our arguments, ROS remappings `a:=b`), as rospy.myargv splits them."""
    ours = [a for a in argv if ":=" not in a]
    return ours, [a for a in argv if ":=" in a]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m agents.ros",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True)
    adapter = commands.add_parser("adapter", help="connect a ROS robot to the fleet server")
    adapter.add_argument("--server", required=True, help="the fleet server's base URL")
    key = adapter.add_mutually_exclusive_group(required=True)
    key.add_argument("--key", help="this robot's agent key")
    key.add_argument("--key-file", help="a file holding the key (kept out of the process list)")
    adapter.add_argument("--config", required=True, help="TOML or JSON, see example.toml")
    adapter.add_argument("--name", help="the vehicle's name (m2m 'from'); default: node_name")
    adapter.add_argument("--m2m-host", default="127.0.0.1", help="this computer's farm-LAN IP")
    adapter.add_argument("--m2m-port", type=int, default=0)
    adapter.add_argument("--buffer", default=":memory:", help="SQLite file for unsent samples")
    adapter.add_argument("--fix-wait", type=float, default=60.0, help="seconds for a first fix")
    adapter.add_argument("--camera-every", type=float, default=5.0, help="seconds per frame")
    adapter.add_argument("--station-name", default="ACS")
    adapter.add_argument("--station-lat", type=float)
    adapter.add_argument("--station-lon", type=float)
    adapter.add_argument("--station-m2m", help="HOST:PORT of the charging station")
    adapter.add_argument("--stats-file", help="write counters here as JSON (for tests)")
    adapter.add_argument("--log-level", default="INFO")
    sim = commands.add_parser("sim-robot", help="a simulated ROS robot node")
    start = demo_farm.VEHICLES["Alsvinn"][2]
    lat, lon = demo_farm.latlon(*start)
    sim.add_argument("--config", required=True)
    sim.add_argument("--lat", type=float, default=lat, help="default: the demo robot's start")
    sim.add_argument("--lon", type=float, default=lon)
    sim.add_argument("--heading", type=float, default=demo_farm.VEHICLES["Alsvinn"][3])
    sim.add_argument("--battery", type=float, default=100.0, help="start level, percent")
    sim.add_argument("--noise-m", type=float, default=0.02, help="GNSS noise sigma, metres")
    sim.add_argument("--log", help="JSON lines: every Twist received, every mute/unmute")
    sim.add_argument("--log-level", default="INFO")
    check = commands.add_parser("check-config", help="validate a config file")
    check.add_argument("config")
    check.add_argument("--log-level", default="WARNING")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    full = list(sys.argv if argv is None else [sys.argv[0], *argv])
    ours, remaps = split_ros_args(full[1:])
    args = _parser().parse_args(ours)
    logging.basicConfig(
        level=getattr(logging, str(args.log_level).upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"config: {exc}", file=sys.stderr)
        return 2
    ros_argv = [full[0], *remaps]
    if args.command == "check-config":
        print(json.dumps(dataclasses.asdict(config), indent=2))
        return 0
    if args.command == "sim-robot":
        return _sim(args, config, ros_argv)
    if args.key_file:
        args.key = _read_key(args.key_file)
    from agents.ros.adapter import run_adapter

    return run_adapter(args, config, ros_argv)


def _read_key(path: str) -> str:
    try:
        with open(path, encoding="utf-8") as handle:
            key = handle.read().strip()
    except OSError as exc:
        raise SystemExit(f"--key-file {path}: {exc.strerror}") from None
    if not key:
        raise SystemExit(f"--key-file {path} is empty")
    return key


def _sim(args: argparse.Namespace, config: RosConfig, ros_argv: list[str]) -> int:
    from agents.ros.sim_robot import run_sim_robot

    run_sim_robot(
        config, args.lat, args.lon, args.heading, args.battery, args.noise_m, args.log, ros_argv
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
