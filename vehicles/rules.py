"""Rules that turn what vehicles report into Events the farmer hears about.

Each rule watches one condition of a vehicle (see vehicles.conditions for the
hysteresis): offline, battery low, a robot outside the farm's fence or its
task's field, a follower halted because its leader link was lost, charging.
A report only touches the conditions whose observation changed, so the hot
path pays nothing while all is well. Task outcomes, Stop and failed file
imports are one-off events and are recorded directly.

Every event goes to the map's events panel (a live 'event' message) and to the
members who chose its kind by e-mail (a job sent on commit).
"""

from collections.abc import Callable
from dataclasses import dataclass
from datetime import timedelta

import orjson
import shapely
from django.conf import settings
from django.db import transaction
from django.utils import timezone

from agents import protocol
from fleet import jobs
from fleet.live import send_to_farm
from fleet.shapes import polygon_from_geojson
from tasks.models import OPEN_STATES, Task
from vehicles.commands import Kind
from vehicles.conditions import Condition
from vehicles.models import Event, EventKind, Vehicle
from vehicles.said import Words

# A follower waits for its leader's first pose when it starts; only a wait this long
# is a lost link (the follower itself halts after 1 s without a fresh pose).
LEADER_LOST_AFTER_S = 3.0


def record(kind: str, words: Words, *, farm_id: int, vehicle: Vehicle | None = None) -> Event:
    """Record one event: listed in the admin, shown live, e-mailed to who chose it."""
    event = Event.objects.create(
        farm_id=farm_id,
        vehicle=vehicle,
        kind=kind,
        message=words.english(),
        text_key=words.key,
        params=dict(words.params),
    )
    send_to_farm(farm_id, "event", event.as_message())
    jobs.send_on_commit(jobs.notify_event, event.id)
    return event


# --- what a vehicle looks like to the rules ----------------------------------


@dataclass(frozen=True)
class Snapshot:
    """The parts of a vehicle the rules compare before and after a report."""

    online: bool
    battery: float | None
    state: str
    reason: str
    waiting_for_leader: bool
    lat: float | None
    lon: float | None

    @classmethod
    def of(cls, vehicle: Vehicle) -> "Snapshot":
        extras = vehicle.extras or {}
        return cls(
            vehicle.online,
            vehicle.battery,
            vehicle.state,
            str(extras.get("reason") or ""),
            bool(extras.get("waiting_for_leader")),
            vehicle.lat,
            vehicle.lon,
        )


# An observation: (active, subject), or None when the rule has no opinion.
Observation = tuple[bool, str] | None


def _battery_low(vehicle: Vehicle, seen: Snapshot) -> Observation:
    # A band, not a line: 24.9 % then 25.1 % then 24.9 % is one "battery low".
    if seen.battery is None or vehicle.kind == Kind.CHARGING_STATION:
        return None
    if seen.battery < settings.BATTERY_LOW:
        return True, ""
    if seen.battery >= settings.BATTERY_LOW + settings.BATTERY_LOW_BAND:
        return False, ""
    return None


def _outside_farm(vehicle: Vehicle, seen: Snapshot) -> Observation:
    if vehicle.kind != Kind.ROBOT_TRACTOR or seen.lat is None or not vehicle.farm.boundary:
        return None
    fence = _prepared(("farm", vehicle.farm_id), vehicle.farm.boundary)
    return not shapely.contains_xy(fence, seen.lon, seen.lat), ""


def _outside_field(vehicle: Vehicle, seen: Snapshot) -> Observation:
    if (
        vehicle.kind != Kind.ROBOT_TRACTOR
        or seen.lat is None
        or seen.state != protocol.FOLLOWING_WAYPOINTS
    ):
        return None
    work = _task_field(vehicle)
    if work is None:
        return None
    task_id, boundary = work
    field = _prepared(("field", task_id), boundary)
    return not shapely.contains_xy(field, seen.lon, seen.lat), str(task_id)


def _leader_lost(vehicle: Vehicle, seen: Snapshot) -> Observation:
    # A follower with no fresh leader pose halts: it says so by holding for a reason that
    # names the leader, or by waiting for its leader while following.
    holding = seen.state == protocol.HOLDING and "leader" in seen.reason
    return holding or (seen.state == protocol.FOLLOWING_LEADER and seen.waiting_for_leader), ""


def _charging(vehicle: Vehicle, seen: Snapshot) -> Observation:
    return seen.state == protocol.CHARGING, ""


@dataclass(frozen=True)
class Rule:
    observe: Callable[[Vehicle, Snapshot], Observation]
    on_kind: str
    on_text: Callable[[Vehicle], Words]
    # The "all clear" event once the condition has settled, or None to re-arm silently.
    off_kind: str | None = None
    off_text: Callable[[Vehicle], Words] | None = None
    # Seconds the condition must hold before it is news (the sweep announces it then).
    on_after_s: float = 0.0


def _said(key: str) -> Callable[[Vehicle], Words]:
    """The words of a vehicle's event: its name and its battery in whole percent."""

    def words(vehicle: Vehicle) -> Words:
        battery = None if vehicle.battery is None else round(vehicle.battery)
        return Words(key, {"vehicle": vehicle.name, "battery": battery})

    return words


def _offline(vehicle: Vehicle) -> Words:
    return Words("offline", {"vehicle": vehicle.name, "seconds": settings.OFFLINE_AFTER})


RULES: dict[str, Rule] = {
    "battery_low": Rule(_battery_low, EventKind.BATTERY_LOW, _said("battery_low")),
    "outside_farm": Rule(_outside_farm, EventKind.LEFT_BOUNDARY, _said("left_farm")),
    "outside_field": Rule(_outside_field, EventKind.LEFT_BOUNDARY, _said("left_field")),
    "leader_lost": Rule(
        _leader_lost,
        EventKind.LEADER_LOST,
        _said("leader_lost"),
        on_after_s=LEADER_LOST_AFTER_S,
    ),
    "charging": Rule(
        _charging,
        EventKind.CHARGING_STARTED,
        _said("charging_started"),
        EventKind.CHARGING_FINISHED,
        _said("charging_finished"),
    ),
    # Observed by the liveness sweep (on) and by the next report (off), not by a rule.
    "offline": Rule(
        lambda vehicle, seen: None,
        EventKind.OFFLINE,
        _offline,
        EventKind.ONLINE,
        _said("online"),
    ),
}


# --- entry points ---------------------------------------------------------------


def after_report(vehicle: Vehicle, before: Snapshot, now=None) -> None:
    """Events from one report; called inside the report's transaction, vehicle locked."""
    now = now or timezone.now()
    after = Snapshot.of(vehicle)
    changed: dict[str, tuple[bool, str]] = {}
    for name, rule in RULES.items():
        seen = rule.observe(vehicle, after)
        if seen is not None and seen != rule.observe(vehicle, before):
            changed[name] = seen
    if not before.online:
        changed["offline"] = (False, "")
    if changed:
        _observe(vehicle, changed, now)


def went_offline(vehicle: Vehicle, now=None) -> None:
    """The liveness sweep found the vehicle silent; it holds the vehicle's row lock."""
    _observe(vehicle, {"offline": (True, "")}, now or timezone.now())


def settle(now=None) -> int:
    """Announce what time decided: conditions that cleared and stayed clear ("back
    online", ...), and delayed onsets that held (a lost leader)."""
    now = now or timezone.now()
    vehicle_ids = set(_pending(now).values_list("vehicle_id", flat=True))
    return sum(_settle_vehicle(vehicle_id, now) for vehicle_id in vehicle_ids)


def import_failed(*, farm_id: int, file_name: str, problem: str, by=None) -> Event | None:
    """For the file importers: a failed import, recorded once however often it is retried."""
    values = {"file": file_name, "problem": problem}
    words = (
        Words("import_failed_by", values | {"user": str(by)})
        if by
        else Words("import_failed", values)
    )
    recent = timezone.now() - timedelta(seconds=settings.EVENT_SETTLE)
    if Event.objects.filter(
        farm_id=farm_id, kind=EventKind.IMPORT_FAILED, message=words.english(), time__gte=recent
    ).exists():
        return None
    return record(EventKind.IMPORT_FAILED, words, farm_id=farm_id)


# --- the machinery ----------------------------------------------------------------


def samples_set_aside(vehicle: Vehicle, notices: list[dict]) -> Event:
    """A vehicle set aside samples it could not send (docs/protocol.md): the farmer hears
    what was wrong, since those samples never reach the track."""
    shown = "; ".join(f"seq {n['seq']}: {n['reason']}" for n in notices[:3])
    more = " …" if len(notices) > 3 else ""
    values = {"vehicle": vehicle.name, "count": len(notices), "words": shown + more}
    words = Words("samples_set_aside", values)
    return record(EventKind.SAMPLES_SET_ASIDE, words, farm_id=vehicle.farm_id, vehicle=vehicle)


def _observe(vehicle: Vehicle, seen: dict[str, tuple[bool, str]], now) -> None:
    rows = {c.name: c for c in Condition.objects.filter(vehicle=vehicle, name__in=list(seen))}
    for name, (active, subject) in seen.items():
        row = rows.get(name) or Condition(vehicle=vehicle, name=name, changed_at=now)
        rule = RULES[name]
        if row.observe(active, now, subject, rule.on_after_s):
            record(rule.on_kind, rule.on_text(vehicle), farm_id=vehicle.farm_id, vehicle=vehicle)


def _pending(now):
    delays = {name: rule.on_after_s for name, rule in RULES.items() if rule.on_after_s}
    return Condition.objects.pending(now, delays)


def _settle_vehicle(vehicle_id: int, now) -> int:
    with transaction.atomic():
        # skip_locked: a report holding the vehicle is newer news; the next sweep settles.
        vehicle = Vehicle.objects.select_for_update(skip_locked=True).filter(pk=vehicle_id).first()
        if vehicle is None:
            return 0
        done = 0
        for row in _pending(now).filter(vehicle=vehicle):
            rule = RULES.get(row.name)
            if rule is None:
                continue
            decided = row.settle(now, rule.on_after_s)
            kind, text = {
                "on": (rule.on_kind, rule.on_text),
                "off": (rule.off_kind, rule.off_text),
            }.get(decided, (None, None))
            if kind and text:
                record(kind, text(vehicle), farm_id=vehicle.farm_id, vehicle=vehicle)
                done += 1
        return done


_SHAPES: dict[tuple[str, int], tuple[bytes, object]] = {}


def _prepared(key: tuple[str, int], geojson: dict):
    """A prepared polygon, parsed once per process and boundary (reports come at 5 Hz)."""
    raw = orjson.dumps(geojson)
    cached = _SHAPES.get(key)
    if cached is None or cached[0] != raw:
        shape = polygon_from_geojson(geojson)
        shapely.prepare(shape)
        if len(_SHAPES) > 10_000:
            _SHAPES.clear()
        _SHAPES[key] = cached = (raw, shape)
    return cached[1]


_FIELDS: dict[tuple[int, int], tuple[int, dict] | None] = {}


def _task_field(vehicle: Vehicle) -> tuple[int, dict] | None:
    """(task id, field boundary) of the route the robot is working, cached per revision."""
    key = (vehicle.id, vehicle.revision)
    if key not in _FIELDS:
        task = (
            Task.objects.filter(vehicle=vehicle, state__in=OPEN_STATES)
            .select_related("field", "route__field")
            .order_by("-id")
            .first()
        )
        field = task and (task.field or (task.route and task.route.field))
        if len(_FIELDS) > 10_000:
            _FIELDS.clear()
        _FIELDS[key] = (task.id, field.boundary) if task and field else None
    return _FIELDS[key]
