"""The autonomous charging station as an explicit state machine.

States: at_wall, moving_to_robot, plugging, plugged, unplugging,
returning_cable, error. One robot is served at a time; others asking meanwhile
are queued and answered `busy` with their place. The farmer's Plug and Unplug
(directives plug_cable / unplug_cable) and Stop override the automatic flow;
an Unplug while nothing is plugged is refused with a clear message. A Plug or
Unplug the server withdraws (cancelled, replaced, expired) is undone: the cable
goes back to the wall, or back into the robot.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agents.behaviours.base import StateMachine, StatusSink, TransitionRefused
from agents.directives import HALT, START, Directive, DirectiveGate, Key
from agents.geo import distance_m
from agents.m2m import Address, M2MSocket, Message, endpoint_address
from agents.protocol import (
    AT_WALL,
    ERROR,
    FAILED,
    MOVING_TO_ROBOT,
    PLUGGED,
    PLUGGING,
    RETURNING_CABLE,
    RUNNING,
    SUCCEEDED,
    UNPLUGGING,
    parse_iso_utc,
)

log = logging.getLogger("agents.behaviours.charger")


# How long each mechanical step takes, in virtual seconds.
STEP_DURATION_S = {MOVING_TO_ROBOT: 4.0, PLUGGING: 2.0, UNPLUGGING: 2.0, RETURNING_CABLE: 4.0}
NEXT_STEP = {
    MOVING_TO_ROBOT: PLUGGING,
    PLUGGING: PLUGGED,
    UNPLUGGING: RETURNING_CABLE,
    RETURNING_CABLE: AT_WALL,
}
REACH_M = 15.0  # the cable reaches a robot parked this close to the station


@dataclass
class Client:
    """A robot being served or waiting."""

    name: str
    address: Address | None
    request_id: str | None = None
    task: Directive | None = None  # the farmer's plug_cable, if that is why
    wants_unplug: bool = False  # the robot itself asked for the cable off


class ChargerBehaviour(StateMachine):
    kind = "charger"
    TRANSITIONS = {
        AT_WALL: frozenset({MOVING_TO_ROBOT, ERROR}),
        MOVING_TO_ROBOT: frozenset({PLUGGING, RETURNING_CABLE, ERROR}),
        PLUGGING: frozenset({PLUGGED, RETURNING_CABLE, ERROR}),
        PLUGGED: frozenset({UNPLUGGING, ERROR}),
        UNPLUGGING: frozenset({RETURNING_CABLE, PLUGGED, ERROR}),
        RETURNING_CABLE: frozenset({AT_WALL, ERROR}),
        ERROR: frozenset({RETURNING_CABLE, AT_WALL}),
    }

    def __init__(
        self,
        name: str,
        m2m: M2MSocket,
        status: StatusSink,
        now: Callable[[], float],
        lat: float | None = None,
        lon: float | None = None,
        battery: Any = None,
    ) -> None:
        super().__init__(name, AT_WALL, now)
        self.m2m = m2m
        self.status = status
        self.lat, self.lon = lat, lon
        self.battery = battery
        self.gate = DirectiveGate()
        self.serving: Client | None = None
        self.queue: list[Client] = []
        self.recently_unplugged: str | None = None
        self.stop_flag = False
        self.paused_for_s = 0.0  # time frozen by Stop inside the current step
        self.last_error = ""
        self.unplug_task: Directive | None = None

    # --- the farmer ---------------------------------------------------------------------

    def on_answer(self, answer: dict[str, Any]) -> None:
        self.stop_flag = bool(answer.get("stop"))
        if self.stop_flag:
            return  # the arm holds still; commands wait until Stop is lifted
        text = answer.get("server_time")
        server_time = parse_iso_utc(str(text)) if text else time.time()
        order = self.gate.read(answer.get("directive"), server_time, self._carrying())
        if order.action == HALT or (order.action == START and self._carrying() is not None):
            self._withdraw(order.why or "replaced by a newer command")
        if order.action == START:
            assert order.directive is not None
            self.command(order.directive)

    def _carrying(self) -> Key | None:
        task = self.unplug_task or (self.serving.task if self.serving else None)
        return task.key if task is not None else None

    def _withdraw(self, why: str) -> None:
        """The answers no longer carry the farmer's Plug or Unplug: undo what it started."""
        serving = self.serving
        if self.unplug_task is not None:
            task, self.unplug_task = self.unplug_task, None
            undo = self.state == UNPLUGGING and not (serving and serving.wants_unplug)
            if undo:
                self.paused_for_s = 0.0
                self.go(PLUGGED, f"farmer's unplug {why}")
            self._halted(task, why, "the cable stays in" if undo else "")
        elif serving is not None and serving.task is not None:
            task, serving.task = serving.task, None
            # A robot that asked by itself still wants the cable; otherwise it goes back.
            undo = serving.request_id is None and self.state in (MOVING_TO_ROBOT, PLUGGING)
            if undo:
                self.paused_for_s = 0.0
                self.go(RETURNING_CABLE, f"farmer's plug {why}")
            self._halted(task, why, "the cable goes back to the wall" if undo else "")

    def _halted(self, directive: Directive, why: str, done: str) -> None:
        message = f"halted ({why})" + (f": {done}" if done else "")
        self.status.report_task_status(directive.task_id, directive.revision, FAILED, 0.0, message)

    def command(self, directive: Directive) -> None:
        try:
            if directive.kind == "plug_cable":
                self._farmer_plug(directive)
            elif directive.kind == "unplug_cable":
                self._farmer_unplug(directive)
            else:
                raise TransitionRefused(f"a charging station cannot do {directive.kind!r}")
        except TransitionRefused as exc:
            log.warning("%s: refused %s: %s", self.name, directive.kind, exc)
            self.status.report_task_status(
                directive.task_id, directive.revision, FAILED, 0.0, str(exc)
            )

    def _farmer_plug(self, directive: Directive) -> None:
        params = directive.params
        name = str(params.get("robot_name") or "robot")
        if self.serving is not None and self.serving.name == name:
            if self.state == PLUGGED:
                self._succeed(directive)  # already done
            else:
                self.serving.task = directive  # already on it: report when plugged
            return
        if self.state != AT_WALL:
            raise TransitionRefused(f"cannot plug {name}: the cable is busy ({self.state})")
        self.serving = Client(name, endpoint_address(params.get("robot_m2m")), task=directive)
        self.go(MOVING_TO_ROBOT, f"farmer: plug {name}")
        self._running(directive)

    def _farmer_unplug(self, directive: Directive) -> None:
        if self.state != PLUGGED:
            what = (
                "nothing is plugged"
                if self.state in (AT_WALL, ERROR)
                else (f"the cable is {self.state.replace('_', ' ')}")
            )
            raise TransitionRefused(f"cannot unplug: {what}")
        self.unplug_task = directive
        self.go(UNPLUGGING, "farmer: unplug")
        self._running(directive)

    def _running(self, directive: Directive) -> None:
        self.status.report_task_status(directive.task_id, directive.revision, RUNNING, 0.0)

    # --- robots over m2m ------------------------------------------------------------------

    def on_message(self, message: Message) -> None:
        if message.type == "plug_request":
            self._on_plug_request(message)
        elif message.type == "unplug_request":
            self._on_unplug_request(message)

    def _reply(self, request: Message, kind: str, **fields: Any) -> None:
        self.m2m.send(request.addr, kind, request_id=request.body.get("request_id"), **fields)

    def _on_plug_request(self, message: Message) -> None:
        robot = message.sender
        if self.serving is not None and self.serving.name == robot:
            self.serving.address, self.serving.request_id = message.addr, message.body["request_id"]
            if self.state == PLUGGED:
                self._reply(message, "plugged")
            else:
                self._reply(message, "busy", queue_position=0)
            return
        too_far = self._too_far(message.body)
        if too_far:
            self._reply(message, "error", message=too_far)
            return
        if self.state == AT_WALL and self.serving is None and not self.stop_flag:
            self.recently_unplugged = None
            self.serving = Client(robot, message.addr, message.body["request_id"])
            self.go(MOVING_TO_ROBOT, f"{robot} asked to be plugged")
            self._reply(message, "busy", queue_position=0)
            return
        self._reply(message, "busy", queue_position=self._enqueue(robot, message))

    def _too_far(self, body: dict[str, Any]) -> str:
        lat, lon = body.get("lat"), body.get("lon")
        if (
            self.lat is None
            or self.lon is None
            or not isinstance(lat, int | float)
            or not isinstance(lon, int | float)
        ):
            return ""
        gap_m = distance_m(self.lat, self.lon, float(lat), float(lon))
        return f"too far from the station ({gap_m:.0f} m)" if gap_m > REACH_M else ""

    def _enqueue(self, robot: str, message: Message) -> int:
        for position, waiting in enumerate(self.queue, start=1):
            if waiting.name == robot:
                waiting.address, waiting.request_id = message.addr, message.body["request_id"]
                return position
        self.queue.append(Client(robot, message.addr, message.body["request_id"]))
        log.info("%s: %s queued at position %d", self.name, robot, len(self.queue))
        return len(self.queue)

    def _on_unplug_request(self, message: Message) -> None:
        robot = message.sender
        serving = self.serving
        if serving is not None and serving.name == robot:
            serving.address, serving.request_id = message.addr, message.body["request_id"]
            serving.wants_unplug = True
            if self.state == PLUGGED:
                self.go(UNPLUGGING, f"{robot} is charged")
            elif self.state in (MOVING_TO_ROBOT, PLUGGING):
                self._answer_unplugged(serving)
                self.go(RETURNING_CABLE, f"{robot} no longer needs the cable")
                return
            self._reply(message, "busy", queue_position=0)
            return
        if self.recently_unplugged == robot:
            self._reply(message, "unplugged")
            return
        for waiting in self.queue:
            if waiting.name == robot:
                self.queue.remove(waiting)
                self._reply(message, "unplugged")
                return
        self._reply(message, "error", message=f"cannot unplug: nothing is plugged into {robot}")

    # --- the mechanical steps -------------------------------------------------------------

    def tick(self, dt_s: float, link_age_s: float) -> None:
        if self.stop_flag:
            self.paused_for_s += dt_s
            return
        duration = STEP_DURATION_S.get(self.state)
        if duration is None or self.time_in_state() - self.paused_for_s < duration - 1e-6:
            return
        self.paused_for_s = 0.0
        self._step_done(NEXT_STEP[self.state])

    def _step_done(self, target: str) -> None:
        serving = self.serving
        name = serving.name if serving else "nobody"
        self.go(target, f"{self.state.replace('_', ' ')} done ({name})")
        if target == PLUGGED and serving is not None:
            self._send(serving, "plugged")
            if serving.task is not None:
                self._succeed(serving.task)
                serving.task = None  # done: an answer still carrying it is old news
        elif target == RETURNING_CABLE and serving is not None:
            self._answer_unplugged(serving)
            if self.unplug_task is not None:
                self._succeed(self.unplug_task)
                self.unplug_task = None
        elif target == AT_WALL:
            self.serving = None
            self._serve_next()

    def _answer_unplugged(self, serving: Client) -> None:
        self._send(serving, "unplugged")
        self.recently_unplugged = serving.name

    def _send(self, client: Client, kind: str) -> None:
        if client.address is not None:
            self.m2m.send(client.address, kind, request_id=client.request_id)

    def _succeed(self, directive: Directive) -> None:
        self.status.report_task_status(directive.task_id, directive.revision, SUCCEEDED, 1.0)

    def _serve_next(self) -> None:
        if not self.queue:
            return
        client = self.queue.pop(0)
        self.serving = client
        self.go(MOVING_TO_ROBOT, f"next in the queue: {client.name}")
        for position, waiting in enumerate(self.queue, start=1):
            if waiting.address is not None:
                self.m2m.send(
                    waiting.address, "busy", request_id=waiting.request_id, queue_position=position
                )

    # --- what the link reports --------------------------------------------------------

    @property
    def moving(self) -> bool:
        return self.state in STEP_DURATION_S

    def sample(self) -> dict[str, Any]:
        extras: dict[str, Any] = {"queue": [c.name for c in self.queue]}
        if self.serving is not None:
            extras["serving"] = self.serving.name
        if self.stop_flag:
            extras["stopped"] = True
        if self.last_error:
            extras["reason"] = self.last_error
        battery = self.battery.level_pct() if self.battery is not None else None
        return {
            "lat": self.lat,
            "lon": self.lon,
            "heading": 0.0 if self.lat else None,
            "speed": 0.0,
            "battery": battery,
            "state": self.state,
            "extras": extras,
        }
