"""The ROS robot's agent: RobotBehaviour, unchanged, driving RosHardware.

The parts are the agents' own (Link, M2MSocket, RobotBehaviour, AgentRunner);
only the hardware differs. It is assembled here rather than through
agents.cli, whose hardware is the simulator or an NMEA receiver (pynmeagps,
which the system Python that runs rospy lacks).
"""

from __future__ import annotations

import argparse
import logging
import threading
import time
from typing import Any, cast

from agents.behaviours.base import Behaviour
from agents.behaviours.common import StationInfo
from agents.behaviours.robot import HOLDING, IDLE, RobotBehaviour
from agents.behaviours.runner import AgentRunner
from agents.clock import VirtualClock
from agents.geo import UtmFrame
from agents.link import Link, SampleBuffer
from agents.m2m import M2MSocket, Message, parse_address
from agents.ros.config import RosConfig, kinematic_limits
from agents.ros.hardware import RosHardware

log = logging.getLogger("agents.ros")

# 50 Hz: a stale leader halts near its 1 s timeout. agents.cli steps a simulated robot
# every 50 ms to keep within its CPU budget; the ROS edge has not been measured at that
# step (it needs ROS 1 to run), so it keeps 20 ms.
TICK_S = 0.02


class RosEdgeBehaviour:
    """The robot's behaviour as the server sees it, with the ROS edge's hold added.

    RobotBehaviour holds by itself when a fix goes bad during a task. An idle
    robot whose sensors fell silent is held still too (the adapter publishes
    zero), and the farmer should read that as holding, with the reason.
    """

    kind = "robot"

    def __init__(self, robot: RobotBehaviour, hardware: RosHardware) -> None:
        self.robot = robot
        self.hardware = hardware

    @property
    def state(self) -> str:
        held = self.robot.state == IDLE and self.hardware.holding_reason()
        return HOLDING if held else self.robot.state

    @property
    def moving(self) -> bool:
        return self.robot.moving

    def on_answer(self, answer: dict[str, Any]) -> None:
        self.robot.on_answer(answer)

    def on_message(self, message: Message) -> None:
        self.robot.on_message(message)

    def tick(self, dt_s: float, link_age_s: float) -> None:
        self.robot.tick(dt_s, link_age_s)

    def sample(self) -> dict[str, Any]:
        sample = self.robot.sample()
        reason = self.hardware.holding_reason()
        if reason:
            sample["extras"]["ros_hold"] = reason
            if sample["state"] == IDLE:
                sample["state"] = HOLDING
                sample["extras"].setdefault("reason", "ros_sensors_silent")
        return sample


def wait_for_position(hardware: RosHardware, timeout_s: float) -> tuple[float, float] | None:
    """The first position from the robot: it picks the UTM zone the controllers work in."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        fix = hardware.pose.fix()
        if fix.lat is not None and fix.lon is not None:
            return fix.lat, fix.lon
        time.sleep(0.05)
    return None


def build_robot(
    args: argparse.Namespace, config: RosConfig, hardware: RosHardware
) -> tuple[AgentRunner, Link, M2MSocket]:
    where = wait_for_position(hardware, args.fix_wait)
    if where is None:
        raise SystemExit(
            f"no usable NavSatFix on {config.topics.fix} within {args.fix_wait:g} s: "
            "is the GNSS driver running and ROS_MASTER_URI right?"
        )
    name = args.name or config.node_name
    clock = VirtualClock(1.0)  # a real robot lives in real time
    m2m = M2MSocket(name, args.m2m_host, args.m2m_port)
    buffer = SampleBuffer(args.buffer)
    link = Link(args.server, args.key, clock, buffer=buffer, m2m_endpoint=m2m.endpoint)
    station = None
    if args.station_lat is not None and args.station_lon is not None:
        address = parse_address(args.station_m2m) if args.station_m2m else None
        station = StationInfo(args.station_name, args.station_lat, args.station_lon, address)
    robot = RobotBehaviour(
        name,
        hardware,
        UtmFrame.around(*where),
        m2m,
        link,
        clock.now,
        limits=kinematic_limits(config),
        station=station,
    )
    camera_every_s = args.camera_every if config.topics.camera else None
    # cast: the runner only reads `state`, which the edge reports but never sets.
    behaviour = cast(Behaviour, RosEdgeBehaviour(robot, hardware))
    runner = AgentRunner(
        behaviour,
        link,
        m2m,
        clock,
        hardware=hardware,
        tick_s=TICK_S,
        camera_every_s=camera_every_s,
        stats_path=args.stats_file,
    )
    return runner, link, m2m


def run_adapter(args: argparse.Namespace, config: RosConfig, ros_argv: list[str]) -> int:
    from agents.ros.bridge import RosBridge  # rospy only now

    bridge = RosBridge(config, argv=ros_argv)
    stop = threading.Event()
    try:
        runner, link, m2m = build_robot(args, config, bridge.hardware)
    except SystemExit:
        bridge.close()
        raise
    log.info("ROS robot %s: boot %s, m2m %s:%d", args.name, link.boot_id, *m2m.address)
    _install_stop(stop)
    link.start()
    try:
        runner.run(stop)
    finally:
        bridge.close()  # zero velocity first, then the rest
        link.close(flush_timeout_s=2.0)
        runner.write_stats()
        m2m.close()
    return 0


def _install_stop(stop: threading.Event) -> None:
    import signal

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
