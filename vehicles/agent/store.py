"""Storing an agent's report and answering with its directive.

One transaction per report: the samples, the vehicle's new state and the task
statuses commit together or not at all, and the vehicle row is locked so two
reports of one vehicle cannot interleave.
"""

import time

from django.conf import settings
from django.db import transaction
from django.utils import timezone

from fleet.live import send_to_farm
from fleet.models import Farm
from fleet.rows import Rows, default_db, hot, time_adapter
from tasks.plans import station_position
from tasks.services import apply_task_status, current_directive
from vehicles import rules, track_hours
from vehicles.agent import writes
from vehicles.agent.validate import Report
from vehicles.commands import Kind
from vehicles.models import TelemetrySample, Vehicle, VehicleKey, hash_key, iso_ms

KEY_TOUCH_INTERVAL_S = 60.0
STATION_CACHE_S, STATION_UNKNOWN_S = 5.0, 1.0

# The report path in hand-written SQL (fleet/rows.py says why). The key, its
# vehicle and the vehicle's farm come in one statement, which also locks the
# vehicle's row (and only that row: locking the farm's too would queue every
# report of the farm behind the one before it in PostgreSQL, bench/ found it;
# SQLite locks the whole file anyway, at BEGIN IMMEDIATE).
VEHICLE_ROWS, FARM_ROWS = Rows(Vehicle), Rows(Farm)
VEHICLE_FOR_KEY = (
    f"SELECT {VEHICLE_ROWS.columns('v')}, {FARM_ROWS.columns('f')}, k.id"
    f" FROM {VehicleKey._meta.db_table} k"
    f" JOIN {VEHICLE_ROWS.table} v ON v.id = k.vehicle_id"
    f" JOIN {FARM_ROWS.table} f ON f.id = v.farm_id"
    " WHERE k.hashed = %s AND k.revoked_at IS NULL"
)
_key_touched: dict[str, float] = {}  # by the key's hash, never reused
_stations: dict[int, tuple[float, dict]] = {}  # farm id: (kept until, station)


def ingest_for_key(
    secret: str, report: Report | None, rows: list[list] | None = None, now=None
) -> dict | None:
    """Store a report and answer it: None for an unknown or revoked key, {} when
    there is only a key to check (the report was refused), else the answer.

    `rows` are the report's sample_rows, when the caller made them already: the
    report writer's callers do, so that with SQLite, where every report of every
    process waits for the write lock, the writer only writes."""
    now = now or timezone.now()
    if rows is None:
        rows = sample_rows(report) if report is not None else []
    # Inside a report writer's group no savepoint: a failure rolls the group back,
    # and the writer stores each of its reports again on its own.
    with transaction.atomic(savepoint=False):
        vehicle = _locked_vehicle_for_key(secret)
        if vehicle is None:
            return None
        if report is None:
            return {}
        answer = _ingest(vehicle, report, rows, now)
    answer["config"] = agent_config(vehicle)
    return answer


def vehicle_for_key(secret: str, touch: bool = True) -> Vehicle | None:
    """The vehicle a bearer key belongs to (its farm loaded), or None. `touch=False`
    for a read-only caller (the doorbell): with SQLite a key's "last used" write
    outside the report writers' turn would wait for their lock."""
    return _vehicle_for_key(secret, lock=False, touch=touch)


def _locked_vehicle_for_key(secret: str) -> Vehicle | None:
    return _vehicle_for_key(secret, lock=default_db().features.has_select_for_update_of)


def _vehicle_for_key(secret: str, *, lock: bool, touch: bool = True) -> Vehicle | None:
    hashed = hash_key(secret)
    row = hot(VEHICLE_FOR_KEY + (" FOR UPDATE OF v" if lock else ""), [hashed], fetch=True)
    if row is None:
        return None
    split = len(VEHICLE_ROWS.fields)
    vehicle = VEHICLE_ROWS.instance(row[:split])
    vehicle.farm = FARM_ROWS.kept_instance(row[split:-1])
    if touch:
        _touch_key(row[-1], hashed)
    return vehicle


def _touch_key(key_id: int, hashed: str) -> None:
    # At most once a minute per process: a write per report would double the
    # cost of the hot path, and "last used" is for the farmer's key list.
    if time.monotonic() - _key_touched.get(hashed, -1e9) > KEY_TOUCH_INTERVAL_S:
        VehicleKey.objects.filter(pk=key_id).update(last_used_at=timezone.now())
        _key_touched[hashed] = time.monotonic()


def _ingest(vehicle: Vehicle, report: Report, samples: list[list], now) -> dict:
    before = rules.Snapshot.of(vehicle)
    # A late backlog into an hour whose map track is built makes that piece stale.
    track_hours.samples_stored(vehicle.id, [s["t"] for s in report.samples], now)
    acked = _acked_seq(vehicle, report)
    moved = _apply_newest(vehicle, report.samples)
    vehicle.last_seen, vehicle.online = now, True
    if report.m2m:
        if vehicle.kind == Kind.CHARGING_STATION and vehicle.m2m() != report.m2m:
            _stations.pop(vehicle.farm_id, None)  # the robots must hear the new endpoint
        vehicle.m2m_host, vehicle.m2m_port = report.m2m["host"], report.m2m["port"]
    writes.save(vehicle, samples)
    rules.after_report(vehicle, before, now)
    apply_task_status(vehicle, report.task_status)
    if report.set_aside:
        rules.samples_set_aside(vehicle, report.set_aside)
    directive = None if vehicle.stop_requested else current_directive(vehicle, now)
    if moved or not before.online:
        send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
    return {
        "acked_seq": acked,
        "directive": directive,
        "stop": vehicle.stop_requested,
        "server_time": iso_ms(timezone.now()),
    }


def sample_rows(report: Report) -> list[list]:
    """The samples' columns after vehicle_id, adapted as the ORM would (times); the
    extras go as the JSON text vehicles.agent.validate measured (both databases cast text
    to their JSON column, and orjson wrote it faster than the ORM would)."""
    adapt_time = time_adapter(default_db())
    return [
        [
            report.boot_id,
            s["seq"],
            adapt_time(s["t"]),
            s["lat"],
            s["lon"],
            s["heading"],
            s["speed"],
            s["battery"],
            s["state"],
            s["extras_json"],
        ]
        for s in report.samples
    ]


def _acked_seq(vehicle: Vehicle, report: Report) -> int | None:
    batch_top = max((s["seq"] for s in report.samples), default=None)
    if report.boot_id == vehicle.boot_id and vehicle.acked_seq is not None:
        top = vehicle.acked_seq if batch_top is None else max(vehicle.acked_seq, batch_top)
    else:
        # A boot we are not tracking (a backlog from before a restart): ask the table,
        # which gets this report's samples only with the vehicle's row (writes.save).
        stored = TelemetrySample.objects.highest_seq(vehicle, report.boot_id)
        top = max((seq for seq in (stored, batch_top) if seq is not None), default=None)
    newest = max((s["t"] for s in report.samples), default=None)
    if report.boot_id == vehicle.boot_id or (
        newest is not None and (vehicle.sample_time is None or newest >= vehicle.sample_time)
    ):
        vehicle.boot_id, vehicle.acked_seq = report.boot_id, top
    return top


def _apply_newest(vehicle: Vehicle, samples: list[dict]) -> bool:
    """Take position and state from the newest sample, unless an older backlog arrives late."""
    if not samples:
        return False
    newest = max(samples, key=lambda s: s["t"])
    if vehicle.sample_time is not None and newest["t"] <= vehicle.sample_time:
        return False
    vehicle.sample_time = newest["t"]
    for name in ("lat", "lon", "heading", "speed", "battery"):
        if newest[name] is not None:
            setattr(vehicle, name, newest[name])
    vehicle.state = newest["state"] or vehicle.state
    vehicle.extras = newest["extras"] or {}
    return True


def agent_config(vehicle: Vehicle) -> dict:
    return {
        "report_interval_idle_s": settings.REPORT_INTERVAL_IDLE,
        "report_interval_moving_s": settings.REPORT_INTERVAL_MOVING,
        "offline_after_s": settings.OFFLINE_AFTER,
        "lease_s": settings.TASK_LEASE,
        "battery_low_pct": settings.BATTERY_LOW,
        "battery_target_pct": settings.BATTERY_TARGET,
        "max_speed_mps": vehicle.max_speed_mps,
        "farm_boundary": vehicle.farm.boundary_ring(),
        "charging_station": charging_station(vehicle)
        if vehicle.kind == Kind.ROBOT_TRACTOR
        else None,
    }


def forget_charging_stations() -> None:
    _stations.clear()


def charging_station(robot: Vehicle) -> dict | None:
    """The farm's station, for the robot's automatic charging.

    Kept a few seconds per farm in the process: it changes when the station moves
    or restarts, and a query (or a Redis round trip) on every 5 Hz report of every
    robot would cost more than the insert.
    """
    kept = _stations.get(robot.farm_id)
    if kept is not None and time.monotonic() < kept[0]:
        return kept[1] or None
    station = (
        Vehicle.objects.filter(farm_id=robot.farm_id, kind=Kind.CHARGING_STATION)
        .order_by("id")
        .first()
    )
    at = station_position(station) if station else None
    found = (
        {"name": station.name, "lat": at[0], "lon": at[1], "m2m": station.m2m()}
        if station and at
        else {}
    )
    # A station that has not reported its endpoint yet is asked again sooner: a
    # robot told "no endpoint" cannot plug in.
    keep_s = STATION_CACHE_S if not station or found.get("m2m") else STATION_UNKNOWN_S
    _stations[robot.farm_id] = (time.monotonic() + keep_s, found)
    return found or None
