"""The robot's visit to the charging station (the paper's Table 1, "Go to charging
station"): drive there by the field exit, ask to be plugged, charge to
`battery_target_pct`, ask to be unplugged, and resume the task it parked.

A visit starts when the battery falls below `battery_low_pct` or the farmer sends
the robot to charge; the farmer may also plug it in from the station's menu. Robot
and station talk the charging protocol over UDP (agents/m2m.py, ChargingClient).
RobotBehaviour (agents/behaviours/robot.py) does the driving and the reporting.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from agents.behaviours.base import StateMachine
from agents.behaviours.common import XY, RobotConfig, StationInfo
from agents.control.kinematics import Pose
from agents.control.pure_pursuit import PurePursuit
from agents.directives import Directive
from agents.geo import UtmFrame
from agents.hardware.interface import Fix, Hardware
from agents.m2m import ChargingClient, M2MSocket, Message
from agents.protocol import (
    CHARGING,
    ERROR,
    FAILED,
    FOLLOWING_WAYPOINTS,
    GOING_TO_CHARGING_STATION,
    GOING_TO_FIELD,
    HOLDING,
    IDLE,
    RUNNING,
    SUCCEEDED,
)

if TYPE_CHECKING:
    from agents.behaviours.robot import RobotTask

log = logging.getLogger("agents.behaviours.robot")


@dataclass
class ChargingVisit:
    """An automatic or commanded trip to the charger and the charge itself."""

    station: StationInfo
    phase: str = "driving"  # driving, asking_plug, queued, plugged, asking_unplug
    task: RobotTask | None = None  # a go_to_charging_station directive, if any
    parked: RobotTask | None = None  # the task to resume afterwards
    client: ChargingClient | None = None
    pursuit: PurePursuit | None = None


class RobotCharging(StateMachine):
    """The charging visit of a robot: the state machine's charging half."""

    # Kept by RobotBehaviour, read and changed here.
    station: StationInfo | None
    frame: UtmFrame
    m2m: M2MSocket
    hw: Hardware
    config: RobotConfig
    fix: Fix
    pose: Pose | None
    task: RobotTask | None
    visit: ChargingVisit | None
    reason: str

    # The driving half's (RobotBehaviour), which a visit uses.
    @property
    def max_speed_mps(self) -> float:
        raise NotImplementedError

    def _report(self, task: RobotTask, status: str, message: str = "", force: bool = False) -> None:
        raise NotImplementedError

    def _fail(self, directive: Directive, message: str) -> None:
        raise NotImplementedError

    def _pursuit(
        self, path_xy: list[XY], speeds: list[float | None] | None = None
    ) -> tuple[PurePursuit, list[XY]]:
        raise NotImplementedError

    def _start_visit(self, task: RobotTask | None, parked: RobotTask | None) -> None:
        if self.station is None:
            if task is not None:
                self._fail(task.directive, "no charging station known")
            return
        visit = ChargingVisit(self.station, task=task, parked=parked)
        path = list(task.path_xy) if task is not None else []
        if not path:
            # By the field exit: where the parked route entered the field, then the station.
            exit_xy = parked.path_xy[:1] if parked is not None and parked.path_xy else []
            path = exit_xy
        station_xy = self.frame.to_xy(self.station.lat, self.station.lon)
        if not path or math.dist(path[-1], station_xy) > 1.0:
            path.append(station_xy)
        visit.client = (
            ChargingClient(self.m2m, self.station.address) if self.station.address else None
        )
        visit.pursuit, _ = self._pursuit(path)
        self.visit = visit
        self.go(GOING_TO_CHARGING_STATION, "charging needed")
        if task is not None:
            self._report(task, RUNNING, force=True)

    def _drive_to_station(self) -> tuple[float, float]:
        visit = self.visit
        if visit is None or self.pose is None:
            return 0.0, 0.0
        assert visit.pursuit is not None
        u, r = visit.pursuit.command(self.pose)
        if visit.task is not None:
            visit.task.pursuit = visit.pursuit
            self._report(visit.task, RUNNING)
        if not visit.pursuit.done:
            return min(u, self.max_speed_mps), r
        self.go(CHARGING, f"arrived at {visit.station.name}")
        self._ask_plug()
        return 0.0, 0.0

    def _ask_plug(self) -> None:
        visit = self.visit
        assert visit is not None
        if visit.client is None:
            self._charging_error("the charging station has no m2m endpoint")
            return
        visit.phase = "asking_plug"
        fix = self.fix
        visit.client.request("plug_request", self._now(), lat=fix.lat, lon=fix.lon)

    def _ask_unplug(self, why: str) -> None:
        visit = self.visit
        assert visit is not None
        log.info("%s: asking to be unplugged (%s)", self.name, why)
        self.hw.battery.set_plugged(False)  # the charger stops as soon as we ask
        visit.phase = "asking_unplug"
        if visit.client is not None:
            visit.client.request("unplug_request", self._now())

    def _charge(self) -> None:
        visit = self.visit
        if visit is None:
            return
        if visit.client is not None and visit.client.tick(self._now()) == "timeout":
            request = "unplug request" if visit.phase == "asking_unplug" else "plug request"
            self._charging_error(f"{visit.station.name} did not answer the {request}")
            return
        level = self.hw.battery.level_pct()
        if visit.phase == "plugged" and level >= self.config.battery_target_pct:
            self._ask_unplug(f"battery at {level:.1f} %")

    def _plugged_by_farmer(self, message: Message) -> None:
        """The farmer pressed Plug on the station: charge to the target, then ask to unplug."""
        station = self.station
        if station is None or message.addr != station.address or self.state not in (IDLE, HOLDING):
            return  # a robot that is driving ignores it: the station cannot reach it anyway
        self.visit = ChargingVisit(
            station, phase="plugged", client=ChargingClient(self.m2m, message.addr)
        )
        self.hw.battery.set_plugged(True)
        self.go(CHARGING, "plugged by the farmer's command")

    def _on_station_answer(self, answer: str, message: Message) -> None:
        visit = self.visit
        assert visit is not None
        if answer == "busy":
            visit.phase = "queued" if visit.phase == "asking_plug" else visit.phase
        elif answer == "plugged" and visit.phase in ("asking_plug", "queued"):
            visit.phase = "plugged"
            self.hw.battery.set_plugged(True)
            log.info("%s: plugged at %.1f %%", self.name, self.hw.battery.level_pct())
        elif answer == "unplugged":
            self.hw.battery.set_plugged(False)
            self._finish_visit()
        elif answer == "error":
            self._charging_error(str(message.body.get("message", "charging station error")))

    def _finish_visit(self) -> None:
        visit = self.visit
        assert visit is not None
        self.visit = None
        if visit.task is not None:
            self._report(visit.task, SUCCEEDED, force=True)
        parked = visit.parked
        if parked is None:
            self.go(IDLE, "charged")
            return
        if parked.state in (FOLLOWING_WAYPOINTS, GOING_TO_FIELD):
            # Back by the field exit (where the route began), then the rest of the route.
            parked.pursuit, parked.tracked_xy = self._pursuit(parked.path_xy)
        self.task = parked
        self.go(parked.state, f"charged; resuming task {parked.directive.task_id}")

    def _charging_error(self, message: str) -> None:
        visit = self.visit
        self.reason = "charging_failed"
        for task in (visit.task, visit.parked) if visit is not None else ():
            if task is not None:
                self._report(task, FAILED, message, force=True)
        if visit is not None and visit.client is not None:
            # Best effort, not retried: a station that hears it puts the cable back
            # instead of serving a robot that has given up.
            visit.client.request("unplug_request", self._now())
            visit.client.pending = None
        self.hw.battery.set_plugged(False)
        self.visit = None
        self.go(ERROR, message)

    def _on_station_message(self, message: Message, now: float) -> None:
        """A datagram of the charging station's (the robot's leader's are not here)."""
        visit = self.visit
        if visit is None and message.type == "plugged":
            self._plugged_by_farmer(message)
            return
        if visit is None or visit.client is None:
            return
        answer = visit.client.handle(message, now)
        if answer is not None:
            self._on_station_answer(answer, message)
