"""Storing an agent's report and answering with its directive.

One transaction per report: the samples, the vehicle's new state and the task
statuses commit together or not at all, and the vehicle row is locked so two
reports of one vehicle cannot interleave.
"""

from datetime import timedelta

from django.conf import settings
from django.core.cache import cache
from django.db import transaction
from django.utils import timezone

from fleet.live import send_to_farm
from tasks.plans import station_position
from tasks.services import apply_task_status, current_directive
from vehicles import rules
from vehicles.commands import Kind
from vehicles.models import TelemetrySample, Vehicle, VehicleKey, hash_key, iso_ms
from vehicles.report import Report

KEY_TOUCH_INTERVAL = timedelta(minutes=1)
STATION_CACHE_S = 5


def vehicle_for_key(secret: str) -> Vehicle | None:
    """The vehicle a bearer key belongs to, or None for an unknown or revoked key."""
    key = (VehicleKey.objects.usable().select_related("vehicle__farm")
           .filter(hashed=hash_key(secret)).first())
    if key is None:
        return None
    now = timezone.now()
    # Touch at most once a minute: a write per report would double the cost of the hot path.
    if key.last_used_at is None or now - key.last_used_at > KEY_TOUCH_INTERVAL:
        VehicleKey.objects.filter(pk=key.pk).update(last_used_at=now)
    return key.vehicle


def ingest(vehicle_id: int, report: Report, now=None) -> dict:
    now = now or timezone.now()
    with transaction.atomic():
        # Lock the vehicle's row only: a plain FOR UPDATE would lock the joined
        # farm row too, and every report of the farm would queue behind it
        # (PostgreSQL; bench/ found it). SQLite locks the whole file anyway.
        vehicle = (Vehicle.objects.select_for_update(of=("self",)).select_related("farm")
                   .get(pk=vehicle_id))
        before = rules.Snapshot.of(vehicle)
        was_online = before.online
        _store_samples(vehicle, report)
        acked = _acked_seq(vehicle, report)
        moved = _apply_newest(vehicle, report.samples)
        vehicle.last_seen, vehicle.online = now, True
        if report.m2m:
            vehicle.m2m_host, vehicle.m2m_port = report.m2m["host"], report.m2m["port"]
        vehicle.save()
        rules.after_report(vehicle, before, now)
        apply_task_status(vehicle, report.task_status)
        directive = None if vehicle.stop_requested else current_directive(vehicle, now)
        if moved or not was_online:
            send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
    return {
        "acked_seq": acked,
        "directive": directive,
        "stop": vehicle.stop_requested,
        "server_time": iso_ms(timezone.now()),
        "config": agent_config(vehicle),
    }


def _store_samples(vehicle: Vehicle, report: Report) -> None:
    if not report.samples:
        return
    rows = [TelemetrySample(vehicle_id=vehicle.id, boot_id=report.boot_id, **sample)
            for sample in report.samples]
    # A re-sent sample hits the unique (vehicle, boot_id, seq) and is skipped.
    TelemetrySample.objects.bulk_create(rows, ignore_conflicts=True)


def _acked_seq(vehicle: Vehicle, report: Report) -> int | None:
    batch_top = max((s["seq"] for s in report.samples), default=None)
    if report.boot_id == vehicle.boot_id and vehicle.acked_seq is not None:
        top = vehicle.acked_seq if batch_top is None else max(vehicle.acked_seq, batch_top)
    else:
        # A boot we are not tracking (a backlog from before a restart): ask the table.
        top = TelemetrySample.objects.highest_seq(vehicle, report.boot_id)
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
        "charging_station": charging_station(vehicle) if vehicle.kind == Kind.ROBOT_TRACTOR
        else None,
    }


def charging_station(robot: Vehicle) -> dict | None:
    """The farm's station, for the robot's automatic charging.

    Cached for a few seconds per farm: it changes when the station moves or restarts,
    and a query on every 5 Hz report of every robot would cost more than the insert.
    """
    key = f"charging-station:{robot.farm_id}"
    found = cache.get(key)
    if found is None:
        station = (Vehicle.objects.filter(farm_id=robot.farm_id, kind=Kind.CHARGING_STATION)
                   .order_by("id").first())
        at = station_position(station) if station else None
        found = {"name": station.name, "lat": at[0], "lon": at[1], "m2m": station.m2m()} \
            if at else {}
        cache.set(key, found, STATION_CACHE_S)
    return found or None
