"""Task dispatch: the only way tasks are created or change state.

Every workflow here runs in one transaction with the vehicle row locked, so
two farmers clicking at once cannot leave a vehicle with two running tasks. The
farmer's commands take the report writers' turn first (fleet/write_turn.py).
"""

from collections.abc import Callable
from datetime import timedelta

from django.conf import settings
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from agents import protocol
from fleet.live import ring_doorbell, send_to_farm
from fleet.models import Field
from fleet.refused import Refused
from fleet.rows import Rows
from fleet.write_turn import in_farmers_turn
from tasks import jobs, plans
from tasks.models import OPEN_STATES, Route, State, Task
from vehicles import rules
from vehicles.commands import Command, Kind, accepts
from vehicles.models import MAX_IMPLEMENT_WIDTH_M, EventKind, Vehicle
from vehicles.said import Words

FOLLOW_MODES = {"back", "left", "right"}
CONTROLLERS = {"default", "paper"}
WAIT = "wait"  # when_offline: let the command wait a while for the vehicle to come back
# The states in which the farmer or the server ended a task: the vehicle may still send
# its last status (where it halted), which is kept without changing the state.
ENDED_BY_US = {State.CANCELLED, State.SUPERSEDED, State.EXPIRED}


@in_farmers_turn
def dispatch(
    *,
    vehicle: Vehicle,
    kind: str,
    params: dict | None = None,
    by=None,
    queue: bool = False,
    when_offline: str | None = None,
) -> Task | None:
    """Give `vehicle` the command `kind`; Stop and Release return None (they are flags,
    not tasks). A task for a vehicle that is offline is refused unless `when_offline`
    is "wait": then it waits OFFLINE_COMMAND_WAIT seconds for the vehicle, and expires."""
    params = params or {}
    if not accepts(vehicle.kind, kind):
        raise Refused(
            _("a %(kind)s cannot %(command)s")
            % {"kind": vehicle.get_kind_display().lower(), "command": _command_words(kind)}
        )
    if kind == Command.STOP:
        stop(vehicle=vehicle, by=by)
        return None
    if kind == Command.RELEASE:
        release(vehicle=vehicle, by=by)
        return None
    with transaction.atomic():
        vehicle = Vehicle.objects.select_for_update().get(pk=vehicle.pk)
        task = _build(vehicle, kind, params)
        expires_at = _expiry(vehicle, when_offline)
        if not queue:
            _supersede_open(vehicle, by)
        vehicle.revision += 1
        _lift_stop(vehicle)  # another command lifts the Stop
        vehicle.save(update_fields=["revision", *STOP_FIELDS])
        task.revision, task.created_by = vehicle.revision, by
        task.expires_at = expires_at
        task.save()
        task.history.create(from_state="", to_state=State.QUEUED, by=by, reason="dispatched")
        send_to_farm(vehicle.farm_id, "task", task.as_message())
        send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
        ring_doorbell(vehicle.id)
    return task


def _expiry(vehicle: Vehicle, when_offline: str | None):
    """When the new task stops being offered: refused at once for an offline vehicle
    unless the farmer asked it to wait (a vehicle that came back an hour later must
    not drive off by itself on an old command)."""
    now = timezone.now()
    if vehicle.is_online(now):
        return Task.default_expiry()
    if when_offline != WAIT:
        wait_s = settings.OFFLINE_COMMAND_WAIT
        raise Refused(
            _(
                "%(name)s is offline (%(silence)s), so it was not sent. Send it with"
                ' when_offline "wait" to let it wait %(wait)s s for %(name)s to come back.'
            )
            % {"name": vehicle.name, "silence": _silence(vehicle, now), "wait": f"{wait_s:g}"},
            field="when_offline",
        )
    return now + timedelta(seconds=settings.OFFLINE_COMMAND_WAIT)


def _silence(vehicle: Vehicle, now) -> str:
    if vehicle.last_seen is None:
        return _("it has never reported")
    seconds = (now - vehicle.last_seen).total_seconds()
    if seconds < 120:
        return _("no report for %(n)s s") % {"n": f"{seconds:.0f}"}
    if seconds < 7200:
        return _("no report for %(n)s min") % {"n": f"{seconds / 60:.0f}"}
    return _("no report for %(n)s h") % {"n": f"{seconds / 3600:.0f}"}


STOP_FIELDS = ["stop_requested", "stopped_at", "stopped_by", "stop_reason"]


def _lift_stop(vehicle: Vehicle) -> None:
    vehicle.stop_requested, vehicle.stopped_at = False, None
    vehicle.stopped_by = vehicle.stop_reason = ""


def stop(*, vehicle: Vehicle, by=None, reason: str = "Stop") -> None:
    """Stop preempts any task and holds until the farmer gives another command."""
    with transaction.atomic():
        vehicle = Vehicle.objects.select_for_update().get(pk=vehicle.pk)
        for task in vehicle.tasks.open():
            _end(task, State.CANCELLED, by=by, reason=reason)
        vehicle.revision += 1
        vehicle.stop_requested, vehicle.stopped_at = True, timezone.now()
        vehicle.stopped_by, vehicle.stop_reason = str(by or ""), reason
        vehicle.save(update_fields=["revision", *STOP_FIELDS])
        rules.record(
            EventKind.STOP, _stop_words(reason, by), farm_id=vehicle.farm_id, vehicle=vehicle
        )
        send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
        ring_doorbell(vehicle.id)


def _stop_words(reason: str, by) -> Words:
    key = "stop_all" if reason == "Stop all" else "stop"
    return Words(f"{key}_by", {"user": str(by)}) if by else Words(key)


def release(*, vehicle: Vehicle, by=None) -> None:
    """Lift a Stop without a new task: the vehicle stays still until it is given one."""
    with transaction.atomic():
        vehicle = Vehicle.objects.select_for_update().get(pk=vehicle.pk)
        if not vehicle.stop_requested:
            raise Refused(
                _("%(name)s is not stopped: there is no Stop to release") % {"name": vehicle.name}
            )
        vehicle.revision += 1
        _lift_stop(vehicle)
        vehicle.save(update_fields=["revision", *STOP_FIELDS])
        words = Words("release_by", {"user": str(by)}) if by else Words("release")
        rules.record(EventKind.RELEASE, words, farm_id=vehicle.farm_id, vehicle=vehicle)
        send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
        ring_doorbell(vehicle.id)


@in_farmers_turn
def release_all(*, farm, by=None) -> int:
    """Release every stopped vehicle of the farm, each in its own transaction (as Stop all)."""
    stopped = list(Vehicle.objects.filter(farm=farm, stop_requested=True).order_by("id"))
    if not stopped:
        raise Refused(_("no vehicle of this farm is stopped"), field="farm")
    released = 0
    for vehicle in stopped:
        try:
            release(vehicle=vehicle, by=by)
            released += 1
        except Refused:
            pass  # released meanwhile by someone else: nothing to lift
    return released


@in_farmers_turn
def stop_all(*, farm, by=None) -> int:
    """Stop every vehicle of the farm (manned tractors too: their agents stop streaming work).

    One transaction per vehicle: holding every vehicle's lock at once could meet a
    group of reports holding some of them in another order (a deadlock in
    PostgreSQL), and each vehicle's Stop stands on its own anyway."""
    vehicles = list(Vehicle.objects.filter(farm=farm).order_by("id"))
    for vehicle in vehicles:
        stop(vehicle=vehicle, by=by, reason="Stop all")
    return len(vehicles)


@in_farmers_turn
def cancel(*, task: Task, by=None) -> Task:
    if not task.is_open():
        raise Refused(
            _("the task is already %(state)s") % {"state": task.get_state_display().lower()},
            field="state",
        )
    with transaction.atomic():
        vehicle = Vehicle.objects.select_for_update().get(pk=task.vehicle_id)
        task.refresh_from_db()
        _end(task, State.CANCELLED, by=by, reason="cancelled by the farmer")
        # A new command revision, so the vehicle's doorbell tells it to report now.
        vehicle.revision += 1
        vehicle.save(update_fields=["revision"])
        ring_doorbell(vehicle.id)
    return task


def _supersede_open(vehicle: Vehicle, by) -> None:
    for task in vehicle.tasks.filter(state__in=OPEN_STATES):
        _end(task, State.SUPERSEDED, by=by, reason="a newer command replaced it")


def _end(task: Task, state: str, *, by, reason: str) -> None:
    """The farmer ended the task: record it, show it, and analyse a finished session."""
    task.advance(state, by=by, reason=reason)
    send_to_farm(task.vehicle.farm_id, "task", task.as_message())
    jobs.after_task_finished(task)


def _command_words(kind: str) -> str:
    try:
        return str(Command(kind).label).lower()
    except ValueError:
        return kind.replace("_", " ")


def _build(vehicle: Vehicle, kind: str, params: dict) -> Task:
    builder = BUILDERS[kind]
    task = builder(vehicle, params)
    # A task may name another implement width than the vehicle's (the work records use it).
    width = params.get("implement_width_m")
    if width is not None:
        if isinstance(width, bool) or not isinstance(width, int | float):
            raise Refused("implement_width_m must be a number", field="implement_width_m")
        if not 0 < width <= MAX_IMPLEMENT_WIDTH_M:
            raise Refused(
                f"implement_width_m must be over 0 and at most {MAX_IMPLEMENT_WIDTH_M:g} m",
                field="implement_width_m",
            )
        task.params = {**task.params, "implement_width_m": float(width)}
    return task


def _farm_object(model, farm_id: int, value, field: str, what: str, **filters):
    if value is None:
        raise Refused(_("pick a %(what)s") % {"what": what}, field=field)
    try:
        return model.objects.get(pk=int(value), farm_id=farm_id, **filters)
    except (TypeError, ValueError, model.DoesNotExist):
        raise Refused(_("no such %(what)s on this farm") % {"what": what}, field=field) from None


def _go_to_field(vehicle: Vehicle, params: dict) -> Task:
    field = _farm_object(Field, vehicle.farm_id, params.get("field_id"), "field_id", _("field"))
    waypoints = plans.route_to_field(vehicle, field)
    return Task(
        vehicle=vehicle,
        kind=Command.GO_TO_FIELD,
        field=field,
        params={"field_id": field.id, "field_name": field.name, "waypoints": waypoints},
    )


def _follow_leader(vehicle: Vehicle, params: dict) -> Task:
    leader = _farm_object(
        Vehicle,
        vehicle.farm_id,
        params.get("leader_id"),
        "leader_id",
        _("leader tractor"),
        kind=Kind.MANNED_TRACTOR,
    )
    mode = params.get("mode", "right")
    if mode not in FOLLOW_MODES:
        raise Refused(_("mode must be back, left or right"), field="mode")
    lambda_m = _number(params.get("lambda_m", 7.0), "lambda_m", 2.0, 50.0)
    controller = params.get("controller", "default")
    if controller not in CONTROLLERS:
        raise Refused(_("controller must be default or paper"), field="controller")
    return Task(
        vehicle=vehicle,
        kind=Command.FOLLOW_LEADER,
        leader=leader,
        params={
            "leader_id": leader.id,
            "leader_name": leader.name,
            "leader_m2m": leader.m2m(),
            "mode": mode,
            "lambda_m": lambda_m,
            "controller": controller,
        },
    )


def _follow_waypoints(vehicle: Vehicle, params: dict) -> Task:
    route = _farm_object(Route, vehicle.farm_id, params.get("route_id"), "route_id", _("route"))
    directive = {"route_id": route.id, "route_name": route.name, "waypoints": route.points}
    if route.speeds:
        directive["speeds"] = route.speeds
    if route.working_legs:
        directive["working_legs"] = route.working_legs
    return Task(vehicle=vehicle, kind=Command.FOLLOW_WAYPOINTS, route=route, params=directive)


def _go_to_charging_station(vehicle: Vehicle, params: dict) -> Task:
    station_id = params.get("station_id")
    if station_id is None:
        station = Vehicle.objects.filter(
            farm_id=vehicle.farm_id, kind=Kind.CHARGING_STATION
        ).first()
        station_id = station.id if station else None
    station = _farm_object(
        Vehicle,
        vehicle.farm_id,
        station_id,
        "station_id",
        _("charging station"),
        kind=Kind.CHARGING_STATION,
    )
    at = plans.station_position(station)
    if at is None:
        raise Refused(_("the charging station has not reported its position yet"), "station_id")
    return Task(
        vehicle=vehicle,
        kind=Command.GO_TO_CHARGING_STATION,
        station=station,
        params={
            "station_id": station.id,
            "station_name": station.name,
            "station_m2m": station.m2m(),
            "station_lat": at[0],
            "station_lon": at[1],
            "waypoints": plans.route_to_station(vehicle, at),
        },
    )


def _plug_cable(vehicle: Vehicle, params: dict) -> Task:
    robot = None
    if params.get("robot_id") is not None:
        robot = _farm_object(
            Vehicle,
            vehicle.farm_id,
            params["robot_id"],
            "robot_id",
            _("robot tractor"),
            kind=Kind.ROBOT_TRACTOR,
        )
    return Task(
        vehicle=vehicle,
        kind=Command.PLUG_CABLE,
        params={
            "robot_id": robot.id if robot else None,
            "robot_name": robot.name if robot else None,
            "robot_m2m": robot.m2m() if robot else None,
        },
    )


def _unplug_cable(vehicle: Vehicle, params: dict) -> Task:
    return Task(vehicle=vehicle, kind=Command.UNPLUG_CABLE, params={})


def _number(value, field: str, low: float, high: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise Refused(_("%(field)s must be a number") % {"field": field}, field=field) from None
    if not low <= number <= high:
        raise Refused(
            _("%(field)s must be between %(low)s and %(high)s")
            % {"field": field, "low": f"{low:g}", "high": f"{high:g}"},
            field=field,
        )
    return number


BUILDERS: dict[str, Callable[[Vehicle, dict], Task]] = {
    Command.GO_TO_FIELD: _go_to_field,
    Command.FOLLOW_LEADER: _follow_leader,
    Command.FOLLOW_WAYPOINTS: _follow_waypoints,
    Command.GO_TO_CHARGING_STATION: _go_to_charging_station,
    Command.PLUG_CABLE: _plug_cable,
    Command.UNPLUG_CABLE: _unplug_cable,
}


# --- what the vehicle hears -------------------------------------------------


TASK_ROWS = Rows(Task)
FIRST_OPEN_TASK = (
    f"SELECT {TASK_ROWS.columns('t')} FROM {TASK_ROWS.table} t WHERE t.vehicle_id = %s"
    f" AND t.state IN ({', '.join(['%s'] * len(OPEN_STATES))}) ORDER BY t.id LIMIT 1"
)


def current_directive(vehicle: Vehicle, now=None) -> dict | None:
    """The directive for the vehicle's next report; stale directives expire unsent."""
    now = now or timezone.now()
    # Every report asks, so the usual answers (nothing to do; the task it is on)
    # come from one hand-written query (fleet/rows.py says why).
    first = TASK_ROWS.first(FIRST_OPEN_TASK, [vehicle.id, *OPEN_STATES])
    if first is None:
        return None
    if first.state == State.RUNNING or (first.state == State.SENT and not first.is_expired(now)):
        return first.directive()
    for task in vehicle.tasks.open().order_by("id"):
        if task.state != State.RUNNING and task.is_expired(now):
            task.advance(State.EXPIRED, reason="not started before it expired")
            send_to_farm(vehicle.farm_id, "task", task.as_message())
            continue
        if task.state == State.QUEUED:
            task.advance(State.SENT, reason="delivered with a report answer")
            send_to_farm(vehicle.farm_id, "task", task.as_message())
        return task.directive()
    return None


def expire_waiting(now=None) -> int:
    """Commands that waited for their vehicle past their time give up (an offline
    vehicle never reports, so nothing else would end them); the number expired."""
    now = now or timezone.now()
    expired = 0
    stale = Task.objects.filter(state__in=[State.QUEUED, State.SENT], expires_at__lte=now)
    for task_id, vehicle_id in stale.values_list("id", "vehicle_id"):
        with transaction.atomic():
            Vehicle.objects.select_for_update().filter(pk=vehicle_id).first()
            task = Task.objects.select_related("vehicle").get(pk=task_id)
            if task.state in (State.QUEUED, State.SENT):
                task.advance(State.EXPIRED, reason="not started before it expired")
                send_to_farm(task.vehicle.farm_id, "task", task.as_message())
                expired += 1
    return expired


def apply_task_status(vehicle: Vehicle, statuses: list[dict]) -> None:
    """What the vehicle says of its tasks; only the current revision counts."""
    for status in statuses:
        task = vehicle.tasks.filter(pk=status["task_id"], revision=status["revision"]).first()
        if task is None:
            continue
        if not task.is_open():
            _keep_last_status(vehicle, task, status)
            continue
        new_state = State.RUNNING if status["status"] == protocol.RUNNING else status["status"]
        task.progress = status["progress"]
        task.message = status["message"] or task.message
        if new_state != task.state:
            task.advance(new_state, reason=status["message"] or f"vehicle reports {new_state}")
            _record_outcome(vehicle, task)
        else:
            task.save(update_fields=["progress", "message", "updated_at"])
        send_to_farm(vehicle.farm_id, "task", task.as_message())


def _keep_last_status(vehicle: Vehicle, task: Task, status: dict) -> None:
    """A task we ended (cancelled, superseded, expired) keeps its state; where the
    vehicle halted it (its progress and words) is still worth keeping. Sent again
    until the vehicle hears the answer, so only a change is written."""
    if task.state not in ENDED_BY_US:
        return
    message = status["message"] or task.message
    if task.progress == status["progress"] and task.message == message:
        return
    task.progress, task.message = status["progress"], message
    task.save(update_fields=["progress", "message", "updated_at"])
    send_to_farm(vehicle.farm_id, "task", task.as_message())


def _record_outcome(vehicle: Vehicle, task: Task) -> None:
    kinds: dict[str, str] = {
        State.SUCCEEDED: EventKind.TASK_SUCCEEDED,
        State.FAILED: EventKind.TASK_FAILED,
    }
    kind = kinds.get(task.state)
    if kind is not None:
        words = Words("task_outcome", {"task": task.kind, "words": task.message or task.state})
        rules.record(kind, words, farm_id=vehicle.farm_id, vehicle=vehicle)
        jobs.after_task_finished(task)
