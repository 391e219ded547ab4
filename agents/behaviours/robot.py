"""The robot tractor's behaviour (the paper's Table 1) as an explicit state machine.

States, in the farmer's words: idle, going_to_field, following_leader,
following_waypoints, going_to_charging_station, charging, stopped, holding
(link lost, no RTK fix, at the fence), error.

Safety rules that win over any task, checked every tick in this order:
the farmer's Stop; the server lease (no answer for `lease_s` -> hold); a fix
that is not RTK (-> hold); the farm fence (halt before it, fail the task).
Below `battery_low_pct` the robot parks its task, drives to the charging
station by the field exit, charges to `battery_target_pct` and resumes.
"""

from __future__ import annotations

import logging
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from agents.behaviours.base import StatusSink, fix_fields
from agents.behaviours.charging_visit import ChargingVisit, RobotCharging
from agents.behaviours.common import (
    XY,
    FarmFence,
    RobotConfig,
    StationInfo,
    remaining_path,
    route_xy,
)
from agents.control.advice import TROUBLE_SLOT_ERROR_M
from agents.control.follow_leader import FollowLeader, LeaderFix
from agents.control.follower import LeaderState, make_follower
from agents.control.kinematics import Limits, Pose
from agents.control.pure_pursuit import PurePursuit
from agents.directives import CARRY_ON, HALT, START, Directive, DirectiveGate, Key, Order
from agents.geo import UtmFrame
from agents.hardware.interface import NO_FIX, Fix, Hardware
from agents.m2m import LeaderLink, M2MSocket, Message, endpoint_address
from agents.protocol import (
    CHARGING,
    ERROR,
    FAILED,
    FOLLOWING_LEADER,
    FOLLOWING_WAYPOINTS,
    GOING_TO_CHARGING_STATION,
    GOING_TO_FIELD,
    HOLDING,
    IDLE,
    RUNNING,
    STOPPED,
    SUCCEEDED,
    parse_iso_utc,
)

log = logging.getLogger("agents.behaviours.robot")


MOTION = frozenset(
    {GOING_TO_FIELD, FOLLOWING_LEADER, FOLLOWING_WAYPOINTS, GOING_TO_CHARGING_STATION}
)
_ALWAYS = frozenset({STOPPED, ERROR})
HOLDING_WORDS = {
    "link_lost": "waiting: no answer from the server",
    "no_rtk_fix": "waiting: no RTK fix",
    "farm_boundary": "halted at the farm boundary: give it a new task",
}

STATUS_EVERY_S = 1.0  # running progress is re-sent at most this often
IN_SLOT_M = TROUBLE_SLOT_ERROR_M  # nearer than this to its slot it is "in the slot", as on the cab
LEADER_STOPPED_MPS = 0.1
TASK_KINDS = {
    "go_to_field": GOING_TO_FIELD,
    "follow_waypoints": FOLLOWING_WAYPOINTS,
    "follow_leader": FOLLOWING_LEADER,
    "go_to_charging_station": GOING_TO_CHARGING_STATION,
}


@dataclass
class RobotTask:
    """One directive being carried out, with what it needs to drive."""

    directive: Directive
    state: str
    path_xy: list[XY] = field(default_factory=list)
    speeds: list[float | None] | None = None
    pursuit: PurePursuit | None = None
    tracked_xy: list[XY] = field(default_factory=list)  # the path the pursuit tracks
    leader: LeaderLink | None = None
    follow: FollowLeader | None = None  # the driving of a follow_leader task
    done_before: float = 0.0  # progress already made before a charging break
    # The legs the implement works (a coverage plan's rows), by their ends; None when
    # the task does not say (the server then infers it).
    working_legs: list[tuple[XY, XY]] | None = None
    said: str = ""  # the message of the last status sent, so a new one goes at once

    @property
    def key(self) -> tuple[int, int]:
        return self.directive.task_id, self.directive.revision

    def progress(self) -> float:
        if self.pursuit is None:
            return self.done_before
        return self.done_before + (1.0 - self.done_before) * self.pursuit.progress


class RobotBehaviour(RobotCharging):
    kind = "robot"
    TRANSITIONS = {
        IDLE: MOTION | _ALWAYS | {HOLDING, CHARGING},
        GOING_TO_FIELD: MOTION | _ALWAYS | {IDLE, HOLDING},
        FOLLOWING_LEADER: MOTION | _ALWAYS | {IDLE, HOLDING},
        FOLLOWING_WAYPOINTS: MOTION | _ALWAYS | {IDLE, HOLDING},
        GOING_TO_CHARGING_STATION: MOTION | _ALWAYS | {IDLE, HOLDING, CHARGING},
        CHARGING: MOTION | _ALWAYS | {IDLE},
        STOPPED: MOTION | {IDLE, ERROR, CHARGING, HOLDING},
        HOLDING: MOTION | _ALWAYS | {IDLE, CHARGING},
        ERROR: MOTION | {IDLE, STOPPED},
    }

    def __init__(
        self,
        name: str,
        hardware: Hardware,
        frame: UtmFrame,
        m2m: M2MSocket,
        status: StatusSink,
        now: Callable[[], float],
        limits: Limits | None = None,
        station: StationInfo | None = None,
        config: RobotConfig | None = None,
    ) -> None:
        super().__init__(name, IDLE, now)
        self.hw = hardware
        self.frame = frame
        self.m2m = m2m
        self.status = status
        self.limits = limits or Limits()
        self.station = station
        self.config = config or RobotConfig()
        self.fence = FarmFence(frame, self.config.farm_boundary)
        self.gate = DirectiveGate()
        self.task: RobotTask | None = None
        self.visit: ChargingVisit | None = None
        self.follower = make_follower("default", self.limits)
        self.may_leave_to_charge = True  # off after a withdrawal or a release
        self.leader_speed_mps: float | None = None  # the last fresh leader pose's
        self.fix: Fix = NO_FIX
        self.pose: Pose | None = None
        self.reason = ""  # why the robot is holding, stopped or in error
        self.before_stop = IDLE
        self.held_state = IDLE
        self.stop_flag = False
        self.u_cmd = 0.0
        self.r_cmd = 0.0
        self._last_status_at = -math.inf

    # --- from the server ------------------------------------------------------------

    def on_answer(self, answer: dict[str, Any]) -> None:
        if self.config.update(answer.get("config")):
            self.fence = FarmFence(self.frame, self.config.farm_boundary)
        station = StationInfo.from_params(self.config.extra.get("charging_station") or {})
        self.station = station or self.station
        if answer.get("stop"):
            self._obey_stop()
            return
        order = self.gate.read(answer.get("directive"), _server_time(answer), self._carrying())
        if self.state == STOPPED:
            self._lift_stop(order)
        if order.action == START:
            assert order.directive is not None
            self.start(order.directive)
        elif order.action == HALT:
            self._withdraw(order.why)

    def _obey_stop(self) -> None:
        self.stop_flag = True
        if self.state != STOPPED:
            self.before_stop = self.state
            self.go(STOPPED, "stop from the farmer")
        self._halt()

    def _lift_stop(self, order: Order) -> None:
        """Stop lifted: resume only the task the answers still carry, else stay idle."""
        self.stop_flag = False
        if self.before_stop == CHARGING:
            self.go(CHARGING, "stop lifted; the charge goes on")
        elif order.action == CARRY_ON and self.before_stop != STOPPED:
            self.go(self.before_stop, "stop lifted")
        else:
            # Released without a task: it stays where it is, even on a low battery.
            self.may_leave_to_charge = False
            if self.visit is not None and self.visit.phase == "driving" and not self._carried():
                self.visit = None  # its own trip to the station ends here too
            self.go(IDLE, "stop lifted; nothing to resume")

    def _carrying(self) -> Key | None:
        task = self._carried()
        return task.key if task is not None else None

    def _carried(self) -> RobotTask | None:
        """The task the farmer's directive put in hand (on its way, held, or parked)."""
        if self.task is not None:
            return self.task
        if self.visit is not None:
            return self.visit.task or self.visit.parked
        return None

    def _withdraw(self, why: str) -> None:
        """The answers no longer carry the task in hand: halt it, say so, go idle."""
        task = self._carried()
        if task is None:
            return
        self._report_halted(task, why)
        self.may_leave_to_charge = False  # nobody asked it to drive anywhere now
        visit = self.visit
        if visit is not None and visit.phase != "driving":
            # At the station the wheels are still. A parked task is forgotten and the
            # charge goes on; a charge the farmer asked for is ended (cable back).
            visit.parked = None
            if visit.task is not None:
                visit.task = None
                if visit.phase != "asking_unplug":
                    self._ask_unplug(why)
            return
        self._drop_task()
        self._halt()
        self.go(IDLE, f"task {task.directive.task_id} {why}")

    def _report_halted(self, task: RobotTask, why: str) -> None:
        """The last status of a task the robot stops carrying out before it is done."""
        done = round(task.progress() * 100)
        self._report(task, FAILED, f"halted at {done} % ({why})", force=True)

    # --- tasks ------------------------------------------------------------------------

    def start(self, directive: Directive) -> None:
        """Begin a new directive; anything else in hand is superseded."""
        target = TASK_KINDS.get(directive.kind)
        try:
            if target is None:
                raise ValueError(f"a robot tractor cannot do {directive.kind!r}")
            task = self._build_task(directive, target)
        except (KeyError, ValueError, TypeError) as exc:
            problem = str(exc) if target is None else f"bad params for {directive.kind}: {exc}"
            self._fail(directive, problem)
            # Whatever was in hand was replaced all the same: it must not go on.
            self._withdraw("replaced by a newer command")
            return
        self.may_leave_to_charge = True
        previous = self._carried()
        if previous is not None and previous.key != directive.key:
            self._report_halted(previous, "replaced by a newer command")
        visit = self.visit
        if visit is not None and visit.phase != "driving":
            if target == GOING_TO_CHARGING_STATION:
                # Already at the station: this charge is now the one the farmer asked for.
                visit.task, visit.parked = task, None
                self._report(task, RUNNING, force=True)
                return
            # At the station: the cable comes off first, then the new task.
            visit.parked, visit.task = task, None
            if visit.phase != "asking_unplug":
                self._ask_unplug("a new task arrived")
            return
        self._drop_task()
        if target == GOING_TO_CHARGING_STATION:
            self._start_visit(task, parked=None)
            return
        self.task = task
        self.go(target, f"task {directive.task_id} rev {directive.revision}")
        self._report(task, RUNNING, force=True)

    def _build_task(self, directive: Directive, target: str) -> RobotTask:
        params = directive.params
        task = RobotTask(directive, target)
        if target == FOLLOWING_LEADER:
            address = endpoint_address(params.get("leader_m2m"))
            if address is None:
                raise ValueError("the leader has no m2m endpoint yet")
            timeout_s = self.config.leader_timeout_s
            task.leader = LeaderLink(self.m2m, address, timeout_s)
            task.follow = FollowLeader(
                params.get("controller") or "default", self.limits, timeout_s
            )
            self.follower = task.follow.follower
            return task
        if target == GOING_TO_CHARGING_STATION:
            station = StationInfo.from_params(params)
            if station is None:
                raise ValueError("station_lat and station_lon are needed")
            self.station = station
        task.path_xy = route_xy(self.frame, params.get("waypoints") or [])
        legs = params.get("working_legs")
        if target == FOLLOWING_WAYPOINTS and isinstance(legs, list):
            ends = [route_xy(self.frame, leg) for leg in legs if len(leg) == 2]
            task.working_legs = [(a, b) for a, b in ends]
        speeds = params.get("speeds")
        task.speeds = list(speeds) if speeds else None
        if not task.path_xy and target != GOING_TO_CHARGING_STATION:
            raise ValueError("no waypoints")
        return task

    def _pursuit(
        self, path_xy: list[XY], speeds: list[float | None] | None = None
    ) -> tuple[PurePursuit, list[XY]]:
        """Pure pursuit along the path from where the robot stands now."""
        start = [(self.pose.x, self.pose.y)] if self.pose is not None else []
        full_speeds = [None, *speeds] if speeds is not None and start else speeds
        tracked = start + path_xy
        pursuit = PurePursuit(tracked, max_speed_mps=self.max_speed_mps, speeds=full_speeds)
        return pursuit, tracked

    def _drop_task(self) -> None:
        self.task = None
        if self.visit is not None:
            self.hw.battery.set_plugged(False)
        self.visit = None
        self.reason = ""

    def _report(self, task: RobotTask, status: str, message: str = "", force: bool = False) -> None:
        now = self._now()
        # New words are news at once; a new figure in the same words ("joining (24 m to
        # go)") waits its turn, or a joining follower would report at every tick.
        force = force or _gist(message) != _gist(task.said)
        if not force and status == RUNNING and now - self._last_status_at < STATUS_EVERY_S:
            return
        self._last_status_at = now
        task.said = message
        progress = 1.0 if status == SUCCEEDED else task.progress()
        d = task.directive
        self.status.report_task_status(d.task_id, d.revision, status, progress, message)

    def _fail(self, directive: Directive, message: str) -> None:
        log.warning("%s: task %s failed: %s", self.name, directive.task_id, message)
        self.status.report_task_status(directive.task_id, directive.revision, FAILED, 0.0, message)

    @property
    def max_speed_mps(self) -> float:
        """The farm's limit for this robot, never above what the drive can do."""
        return min(self.config.max_speed_mps, self.limits.max_speed_mps)

    # --- the control tick -------------------------------------------------------------

    def tick(self, dt_s: float, link_age_s: float) -> None:
        self.fix = self.hw.pose.fix()
        self.pose = self._pose_from(self.fix)
        if self.state == STOPPED:
            self._halt()
            return
        self._check_lease_and_fix(link_age_s)
        self._check_battery()
        u, r = self._step_state(dt_s)
        u, r = self._guard_fence(u, r)
        self.u_cmd, self.r_cmd = u, r
        self.hw.drive.command(u, r)

    def _pose_from(self, fix: Fix) -> Pose | None:
        if not fix.usable_for_control:
            return None
        assert fix.lat is not None and fix.lon is not None and fix.heading_deg is not None
        x, y = self.frame.to_xy(fix.lat, fix.lon)
        # The receiver's heading is a true one; control works in the UTM grid.
        return Pose(x, y, self.frame.theta_from_true(fix.heading_deg, fix.lat, fix.lon))

    def _check_lease_and_fix(self, link_age_s: float) -> None:
        lost = link_age_s > self.config.lease_s
        no_fix = self.pose is None
        if self.state in MOTION and (lost or no_fix):
            self.held_state = self.state
            self.reason = "link_lost" if lost else "no_rtk_fix"
            self.go(HOLDING, f"{self.reason}: link {link_age_s:.1f} s, fix {self.fix.quality}")
        elif (
            self.state == HOLDING
            and self.reason in ("link_lost", "no_rtk_fix")
            and not lost
            and not no_fix
        ):
            self.reason = ""
            self.go(self.held_state, "link and fix are back")

    def _check_battery(self) -> None:
        level = self.hw.battery.level_pct()
        if level >= self.config.battery_low_pct or self.station is None:
            return
        if not self.may_leave_to_charge:
            return  # halted or released by the farmer: it waits for a command
        if self.state not in (IDLE, FOLLOWING_WAYPOINTS, GOING_TO_FIELD, FOLLOWING_LEADER):
            return
        parked = self.task
        if parked is not None and parked.pursuit is not None:
            # Remember how far we got, so the resumed task starts where this one stopped.
            parked.done_before = parked.progress()
            parked.path_xy = self._not_yet_driven(parked)
            parked.speeds = None
            parked.pursuit = None
        self.task = None
        log.info(
            "%s: battery %.2f %% below %.0f %%: going to charge",
            self.name,
            level,
            self.config.battery_low_pct,
        )
        self._start_visit(None, parked)

    @staticmethod
    def _not_yet_driven(task: RobotTask) -> list[XY]:
        assert task.pursuit is not None
        rest = remaining_path(task.tracked_xy, task.pursuit.progress)
        return rest[1:] or rest

    def _step_state(self, dt_s: float) -> tuple[float, float]:
        if self.state in (FOLLOWING_WAYPOINTS, GOING_TO_FIELD):
            return self._follow_route()
        if self.state == FOLLOWING_LEADER:
            return self._follow_leader(dt_s)
        if self.state == GOING_TO_CHARGING_STATION:
            return self._drive_to_station()
        if self.state == CHARGING:
            self._charge()
        return 0.0, 0.0

    def _follow_route(self) -> tuple[float, float]:
        task = self.task
        if task is None or self.pose is None:
            return 0.0, 0.0
        if task.pursuit is None:
            task.pursuit, task.tracked_xy = self._pursuit(task.path_xy, task.speeds)
        u, r = task.pursuit.command(self.pose)
        if task.pursuit.done:
            self._report(task, SUCCEEDED, force=True)
            self.task = None
            self.go(IDLE, f"task {task.directive.task_id} done")
            return 0.0, 0.0
        self._report(task, RUNNING)
        return min(u, self.max_speed_mps), r

    def _follow_leader(self, dt_s: float) -> tuple[float, float]:
        """Prediction, gaps, halt, rejoin and the protective stop: agents.control.follow_leader,
        the same code the realistic scenario drives."""
        task = self.task
        if task is None or task.leader is None or task.follow is None or self.pose is None:
            return 0.0, 0.0
        now = self._now()
        task.leader.tick(now)
        params = task.directive.params
        mode = str(params.get("mode") or "back")
        lambda_m = float(params.get("lambda_m") or 5.0)
        fix = self._leader_fix(task.leader, now)
        u, r = task.follow.command(now, self.pose, fix, mode, lambda_m, self.max_speed_mps)
        # The farmer's words need the leader's speed only while its pose is fresh.
        fresh = fix is not None and not task.follow.waiting_for_leader
        self.leader_speed_mps = fix.state.v if fresh and fix is not None else None
        self._report(task, RUNNING, self._follow_words(task))
        return u, r

    def _leader_fix(self, link: LeaderLink, now: float) -> LeaderFix | None:
        """The leader's latest pose in the farm's grid, with its age."""
        pose = link.latest
        if pose is None:
            return None
        x, y = self.frame.to_xy(pose.lat, pose.lon)
        theta = self.frame.theta_from_true(pose.heading_deg, pose.lat, pose.lon)
        state = LeaderState(x, y, theta, pose.speed_mps, pose.yaw_rate_rps)
        return LeaderFix(state, link.age_s(now), pose.in_field)

    @property
    def waiting_for_leader(self) -> bool:
        follow = self._follow()
        return follow is not None and follow.waiting_for_leader

    @property
    def too_close(self) -> bool:
        follow = self._follow()
        return follow is not None and follow.too_close

    def _follow(self) -> FollowLeader | None:
        if self.state != FOLLOWING_LEADER or self.task is None:
            return None
        return self.task.follow

    # --- from other vehicles ---------------------------------------------------------

    def on_message(self, message: Message) -> None:
        now = self._now()
        if self.task is not None and self.task.leader is not None:
            if self.task.leader.handle(message, now):
                return
        self._on_station_message(message, now)

    # --- safety -----------------------------------------------------------------------

    def _guard_fence(self, u: float, r: float) -> tuple[float, float]:
        if self.pose is None or u <= 0.0 or self.fence.polygon is None:
            return u, r
        # Brake for the speed the robot has now, or will have within half a second.
        actual = abs(self.fix.speed_mps or 0.0)
        speed = max(actual, min(u, actual + self.limits.max_accel_mps2 * 0.5))
        p = self.pose
        if self.fence.stays_inside(
            p.x, p.y, p.theta, speed, self.limits.max_accel_mps2, self.limits.lag_s
        ):
            return u, r
        self._halt_at_fence()
        return 0.0, 0.0

    def _halt_at_fence(self) -> None:
        message = "halted at the farm boundary: the robot would have left the farm"
        task = self.task or (self.visit.task if self.visit else None)
        if task is not None:
            self._report(task, FAILED, message, force=True)
        self.task = None
        self.visit = None
        self.reason = "farm_boundary"
        self.go(HOLDING, message)

    def _halt(self) -> None:
        self.u_cmd = self.r_cmd = 0.0
        self.hw.drive.command(0.0, 0.0)

    # --- what the farmer is told -------------------------------------------------------

    def _follow_words(self, task: RobotTask) -> str:
        """How a follow-leader task is going (its progress is not a percentage)."""
        if self.leader_speed_mps is None:
            heard = task.leader is not None and task.leader.latest is not None
            if heard and task.follow is not None and task.follow.clearing_way:
                return "leader link lost: moving clear of the tractor's path"
            return "waiting: leader link lost" if heard else "waiting for the leader's position"
        if self.too_close:
            return "waiting: too close to the leader"
        error_m = float(self.follower.slot_error_m)
        if error_m > IN_SLOT_M:
            to_go = f"{error_m:.0f}" if error_m >= 10 else f"{error_m:.1f}"
            return f"joining ({to_go} m to go)"
        if abs(self.leader_speed_mps) < LEADER_STOPPED_MPS:
            return "waiting: leader stopped"
        return "in the slot"

    def waiting_words(self) -> str:
        """Why the robot is waiting, in the farmer's words ("" when it is not)."""
        if self.state == HOLDING:
            return HOLDING_WORDS.get(self.reason, "waiting")
        if self.state == FOLLOWING_LEADER and self.task is not None:
            words = self._follow_words(self.task)
            return words if words.startswith("waiting") else ""
        level = self.hw.battery.level_pct()
        visit = self.visit
        if visit is not None and visit.parked is not None and visit.phase != "driving":
            if visit.phase == "queued":
                return f"waiting: queued at {visit.station.name}"
            return f"waiting: charging before it carries on ({level:.0f} %)"
        if self.state == IDLE and not self.may_leave_to_charge:
            if level < self.config.battery_low_pct:
                return f"battery low ({level:.0f} %): send it to the charging station"
        return ""

    # --- what the link reports --------------------------------------------------------

    @property
    def moving(self) -> bool:
        return self.state in MOTION or abs(self.fix.speed_mps or 0.0) > 0.05

    def working(self) -> bool | None:
        """Whether the implement works now: on a row of a coverage plan, not on the
        road nor in a headland turn. None when the task does not say which legs are rows
        (a follower's work is inferred by the server)."""
        if self.state == FOLLOWING_LEADER:
            return None
        task = self.task
        if self.state != FOLLOWING_WAYPOINTS or task is None or task.working_legs is None:
            return False
        segment = task.pursuit.current_segment if task.pursuit is not None else None
        return segment is not None and any(_same_leg(segment, leg) for leg in task.working_legs)

    def sample(self) -> dict[str, Any]:
        extras: dict[str, Any] = {"fix": self.fix.quality}
        if self.reason:
            extras["reason"] = self.reason
        task = self.task or (self.visit.task if self.visit else None)
        if task is not None:
            extras["task_id"] = task.directive.task_id
            extras["progress"] = round(task.progress(), 4)
            if task.pursuit is not None:
                extras["cross_track_m"] = round(task.pursuit.cross_track_error_m, 3)
        if self.state == FOLLOWING_LEADER:
            extras["waiting_for_leader"] = self.waiting_for_leader
            extras["too_close_to_leader"] = self.too_close
            extras["slot_error_m"] = round(float(self.follower.slot_error_m), 3)
            # For the cab page's driver advice (agents.control.advice).
            extras["saturated"] = bool(self.follower.saturated)
            extras["slot_speed_mps"] = round(float(self.follower.slot_speed_mps), 3)
        if self.visit is not None:
            extras["charge_phase"] = self.visit.phase
        waiting = self.waiting_words()
        if waiting:
            extras["waiting"] = waiting
        extras["u_cmd"] = round(self.u_cmd, 3)
        working = self.working()
        if working is not None:
            extras["working"] = working
        return {
            **fix_fields(self.fix),
            "battery": round(self.hw.battery.level_pct(), 2),
            "state": self.state,
            "extras": extras,
        }


def _same_leg(segment: tuple[XY, XY], leg: tuple[XY, XY], tolerance_m: float = 0.3) -> bool:
    """The segment lies along the leg: both its ends on it (a path rebuilt after a hold
    starts where the robot stood, part way along a row)."""
    return all(_to_segment_m(point, leg) <= tolerance_m for point in segment)


def _to_segment_m(point: XY, leg: tuple[XY, XY]) -> float:
    (x0, y0), (x1, y1) = leg
    dx, dy = x1 - x0, y1 - y0
    length2 = dx * dx + dy * dy
    f = 0.0 if length2 == 0 else ((point[0] - x0) * dx + (point[1] - y0) * dy) / length2
    f = min(max(f, 0.0), 1.0)
    return math.dist(point, (x0 + f * dx, y0 + f * dy))


def _gist(message: str) -> str:
    return re.sub(r"[0-9.]+", "#", message)


def _server_time(answer: dict[str, Any]) -> float:
    text = answer.get("server_time")
    return parse_iso_utc(str(text)) if text else time.time()
