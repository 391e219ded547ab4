"""From stored telemetry to work records, worked-area rasters and swath pieces.

Run as a periodic job (tasks.jobs.update_work, every few seconds), never in the
report request: each run reads every vehicle's samples since its cursor, in time
order, and turns each step from one sample to the next into distance, time,
battery and (when the implement works inside a field) a stamp on that field's
raster for the day. Only samples newer than the cursor's are read, so a sample sent
again, or one older than what was read already, never counts twice; the newest
SETTLE_S seconds wait for the next run, so reports still being stored by another
process land in order.
"""

import math
from collections import defaultdict
from dataclasses import dataclass, field
from datetime import date, datetime, timedelta

import numpy as np
import shapely
from django.db import transaction
from django.utils import timezone
from shapely import unary_union
from shapely.geometry import LineString, Point, mapping, shape
from shapely.geometry.base import BaseGeometry

from fleet.geo import UtmFrame
from fleet.models import Field
from tasks.work.models import RecordKind, WorkArea, WorkCursor, WorkRecord, WorkSwath
from tasks.work.raster import CELLS_PER_WIDTH, Raster, Stamp
from vehicles.commands import Kind
from vehicles.models import TelemetrySample, Vehicle

SETTLE_S = 1.0
GAP_S = 5.0  # a longer silence is a gap: no distance or area is guessed across it
# Inferred working: moving, and bending less than this per metre (a turn of 15 m radius).
# Per metre, not per second: a receiver's heading jitters by a fraction of a degree
# from sample to sample, which at 10 Hz is many degrees a second on a straight row.
TURNING_DEG_M = math.degrees(1 / 15)
MOVING_MPS = 0.2
STANDING_M = 0.01  # a step shorter than this is a vehicle standing still
BATCH = 20_000  # samples per vehicle per run
PASS_SPAN = 10**9  # pass ids: vehicle id * PASS_SPAN + the vehicle's pass number
MIN_CELL_M, MAX_CELL_M = 0.1, 2.0


@dataclass
class FieldFrame:
    field: Field
    frame: UtmFrame
    shape_xy: BaseGeometry
    shape_lonlat: BaseGeometry

    def xy(self, lat: float, lon: float) -> tuple[float, float]:
        return self.frame.to_xy(lat, lon)

    def to_lonlat(self, geometry: BaseGeometry) -> BaseGeometry:
        def back(xy: np.ndarray) -> np.ndarray:
            lats, lons = self.frame.many_to_latlon(xy[:, 0], xy[:, 1])
            return np.column_stack([lons, lats])

        return shapely.transform(geometry, back)


_frames: dict[int, tuple[str, FieldFrame]] = {}  # field id: (boundary text, frame)
_rasters: dict[tuple[int, date], tuple[int, Raster]] = {}  # (field, day): (version, raster)


def field_frame(field_row: Field) -> FieldFrame:
    key = str(field_row.boundary)
    kept = _frames.get(field_row.id)
    if kept is not None and kept[0] == key:
        return kept[1]
    lonlat = shape(field_row.boundary)
    centre = lonlat.centroid
    frame = UtmFrame.around(centre.y, centre.x)

    def there(lonlat_xy: np.ndarray) -> np.ndarray:
        return np.column_stack(frame.many_to_xy(lonlat_xy[:, 1], lonlat_xy[:, 0]))

    made = FieldFrame(field_row, frame, shapely.transform(lonlat, there), lonlat)
    _frames[field_row.id] = (key, made)
    return made


@dataclass
class Delta:
    """What one run adds to one record."""

    started_at: datetime | None = None
    ended_at: datetime | None = None
    distance_m: float = 0.0
    worked_distance_m: float = 0.0
    working_s: float = 0.0
    worked_m2: float = 0.0
    overlap_m2: float = 0.0
    battery_used_pct: float = 0.0
    inferred: bool = False
    width_m: float = 0.0

    def add_time(self, t: datetime) -> None:
        self.started_at = t if self.started_at is None else min(self.started_at, t)
        self.ended_at = t if self.ended_at is None else max(self.ended_at, t)


@dataclass
class Run:
    """One vehicle's part of a run."""

    vehicle: Vehicle
    deltas: dict[tuple, Delta] = field(default_factory=lambda: defaultdict(Delta))
    lines: dict[tuple, list[tuple[list, float]]] = field(default_factory=lambda: defaultdict(list))
    rasters: dict[tuple[int, date], Raster] = field(default_factory=dict)  # the run's, shared


def update_all(now: datetime | None = None) -> int:
    """One run over every vehicle with new samples; the number of samples read.

    One transaction: the cursors are locked first (a second worker waits, then reads
    on from where this one stopped), and each raster touched is saved once at the end
    (five machines on a field: one save, not five)."""
    now = now or timezone.now()
    until = now - timedelta(seconds=SETTLE_S)
    read = 0
    with transaction.atomic():
        cursors = {c.vehicle_id: c for c in WorkCursor.objects.select_for_update()}
        rasters: dict[tuple[int, date], Raster] = {}
        fields: dict[int, list[FieldFrame]] = {}
        for vehicle in Vehicle.objects.select_related("farm").order_by("id"):
            read += _update_vehicle(vehicle, cursors.get(vehicle.id), until, rasters, fields)
        _save_rasters(rasters)
    return read


def _update_vehicle(
    vehicle: Vehicle,
    cursor: WorkCursor | None,
    until: datetime,
    rasters: dict[tuple[int, date], Raster],
    farm_fields: dict[int, list[FieldFrame]],
) -> int:
    samples = _new_samples(vehicle, cursor, until)
    if not samples:
        return 0
    if vehicle.farm_id not in farm_fields:
        farm_fields[vehicle.farm_id] = [
            field_frame(f) for f in Field.objects.filter(farm_id=vehicle.farm_id)
        ]
    fields = farm_fields[vehicle.farm_id]
    run = Run(vehicle, rasters=rasters)
    previous = _restored(cursor.last_sample) if cursor else None
    pass_id = cursor.pass_id if cursor else vehicle.id * PASS_SPAN
    pass_s = cursor.pass_s_m if cursor else 0.0
    widths = _task_widths(vehicle, samples)
    for sample in samples:
        if previous is not None:
            pass_id, pass_s = _step(run, fields, widths, previous, sample, pass_id, pass_s)
        previous = sample
    _save_records(run)
    _save_swaths(run, {f.field.id: f for f in fields})
    assert previous is not None  # there were samples
    cursor = cursor or WorkCursor(vehicle=vehicle)
    cursor.last_t = previous["t"]
    cursor.last_sample = {**previous, "t": previous["t"].isoformat()}
    cursor.pass_id, cursor.pass_s_m = pass_id, pass_s
    cursor.save()
    return len(samples)


def _new_samples(vehicle: Vehicle, cursor: WorkCursor | None, until: datetime) -> list[dict]:
    found = TelemetrySample.objects.filter(vehicle=vehicle, lat__isnull=False, t__lte=until)
    if cursor is not None:
        found = found.filter(t__gt=cursor.last_t)
    rows = found.order_by("t", "id").values(
        "t", "lat", "lon", "heading", "speed", "battery", "extras"
    )
    samples: list[dict] = []
    last_t = None
    for value in rows[:BATCH]:
        row: dict = dict(value)
        if row["t"] == last_t:
            continue  # two samples of one moment: one place, the first is kept
        last_t = row["t"]
        extras = row.pop("extras") or {}
        row["working"] = extras.get("working") if isinstance(extras, dict) else None
        row["task_id"] = extras.get("task_id") if isinstance(extras, dict) else None
        samples.append(row)
    return samples


def _restored(sample: dict) -> dict:
    return {**sample, "t": datetime.fromisoformat(sample["t"])}


def _task_widths(vehicle: Vehicle, samples: list[dict]) -> dict[int, float]:
    """The working width of each of the vehicle's tasks the samples name (a task may
    name its own, params.implement_width_m); a task id that is not the vehicle's is
    dropped from the samples."""
    from tasks.models import Task

    ids = {s["task_id"] for s in samples if type(s["task_id"]) is int}
    found = (
        Task.objects.filter(vehicle=vehicle, id__in=ids).values_list("id", "params") if ids else []
    )
    widths = {}
    for task_id, params in found:
        width = (params or {}).get("implement_width_m")
        ok = isinstance(width, int | float) and 0 < width <= 60
        widths[task_id] = float(width) if ok and width is not None else vehicle.implement_width_m
    for sample in samples:
        if sample["task_id"] not in widths:
            sample["task_id"] = None
    return widths


def _field_of(fields: list[FieldFrame], lat: float, lon: float) -> FieldFrame | None:
    point = Point(lon, lat)
    return next((f for f in fields if f.shape_lonlat.covers(point)), None)


def _working(a: dict, b: dict, step_m: float, in_field: bool) -> tuple[bool, bool]:
    """(working, inferred) for the step from a to b: what a said (the implement keeps
    its state until the next sample), else inside a field, moving and not turning."""
    if isinstance(a.get("working"), bool):
        return a["working"], False
    if not in_field or (a.get("speed") or 0.0) < MOVING_MPS:
        return False, True
    if a.get("heading") is None or b.get("heading") is None:
        return True, True
    turn = abs((b["heading"] - a["heading"] + 180.0) % 360.0 - 180.0)
    return turn < TURNING_DEG_M * max(step_m, 0.1), True


def _step(
    run: Run,
    fields: list[FieldFrame],
    widths: dict[int, float],
    a: dict,
    b: dict,
    pass_id: int,
    pass_s: float,
) -> tuple[int, float]:
    dt_s = (b["t"] - a["t"]).total_seconds()
    if dt_s <= 0 or dt_s > GAP_S:
        return pass_id + 1, 0.0
    vehicle = run.vehicle
    where = _field_of(fields, a["lat"], a["lon"])
    task_id = a["task_id"]
    width = widths.get(task_id, vehicle.implement_width_m) if task_id else vehicle.implement_width_m
    frame = where or (fields[0] if fields else None)
    if frame is None:
        ax, ay, bx, by = 0.0, 0.0, 0.0, 0.0
    else:
        ax, ay = frame.xy(a["lat"], a["lon"])
        bx, by = frame.xy(b["lat"], b["lon"])
    step_m = math.hypot(bx - ax, by - ay)
    if step_m < STANDING_M:
        return pass_id, pass_s  # standing: nothing done (no record for a parked tractor)
    working, inferred = _working(a, b, step_m, where is not None)
    used = max((a.get("battery") or 0.0) - (b.get("battery") or 0.0), 0.0)
    if a.get("battery") is None or b.get("battery") is None:
        used = 0.0
    day = a["t"].date()
    keys: list[tuple[RecordKind, int | None, date, int | None]] = []
    if where is not None:
        keys.append((RecordKind.DAY, where.field.id, day, None))
    if task_id is not None:
        keys.append((RecordKind.TASK, where.field.id if where else None, day, task_id))
    stamp = Stamp()
    if working and where is not None:
        a_off, b_off = _offset((ax, ay), (bx, by), vehicle.implement_offset_m)
        raster = _raster(run, where, day, width)
        stamp = raster.stamp(a_off, b_off, width, pass_id, pass_s, joint=pass_s > 0)
        _extend(run.lines[(where.field.id, day, task_id)], a_off, b_off, width)
        pass_s += step_m
    elif not working:
        pass_id, pass_s = pass_id + 1, 0.0
    for key in keys:
        delta = run.deltas[key]
        delta.add_time(a["t"])
        delta.add_time(b["t"])
        delta.distance_m += step_m
        delta.battery_used_pct += used
        delta.inferred |= inferred and working
        delta.width_m = width
        if working and where is not None:
            delta.worked_distance_m += step_m
            delta.working_s += dt_s
            delta.worked_m2 += stamp.worked_m2
            delta.overlap_m2 += stamp.again_m2
    return pass_id, pass_s


def _extend(paths: list[tuple[list, float]], a: tuple, b: tuple, width_m: float) -> None:
    """Add the segment a-b to the last path if it goes on from its end, else start one."""
    if paths and paths[-1][1] == width_m and paths[-1][0][-1] == a:
        paths[-1][0].append(b)
    else:
        paths.append(([a, b], width_m))


def _offset(a: tuple, b: tuple, offset_m: float) -> tuple[tuple, tuple]:
    """The implement's centre line: `offset_m` right of the vehicle's path."""
    if not offset_m:
        return a, b
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy) or 1.0
    rx, ry = dy / length * offset_m, -dx / length * offset_m
    return (a[0] + rx, a[1] + ry), (b[0] + rx, b[1] + ry)


def _raster(run: Run, where: FieldFrame, day: date, width_m: float) -> Raster:
    """The field's raster for the day: the one this process holds if the database has
    no newer one (another worker's), else loaded; checked once per run."""
    key = (where.field.id, day)
    if key in run.rasters:
        return run.rasters[key]
    row = WorkArea.objects.filter(field_id=where.field.id, day=day).only("version").first()
    kept = _rasters.get(key)
    if kept is not None and kept[0] == (row.version if row is not None else -1):
        raster = kept[1]
    elif row is not None:
        raster = Raster.loads(bytes(WorkArea.objects.get(pk=row.pk).raster))
    else:
        cell = min(max(width_m / CELLS_PER_WIDTH, MIN_CELL_M), MAX_CELL_M)
        raster = Raster(where.shape_xy, cell)
    _rasters.pop(key, None)  # until it is saved, the process holds no good copy
    run.rasters[key] = raster
    return raster


def _save_rasters(rasters: dict[tuple[int, date], Raster]) -> None:
    for (field_id, day), raster in rasters.items():
        area, _ = WorkArea.objects.get_or_create(
            field_id=field_id, day=day, defaults={"raster": b""}
        )
        area.raster = raster.dumps()
        area.covered_m2, area.twice_m2 = raster.covered_m2, raster.twice_m2
        area.version = (area.version or 0) + 1
        area.save()
        _rasters[(field_id, day)] = (area.version, raster)


def _save_records(run: Run) -> None:
    vehicle = run.vehicle
    driver = "autonomous" if vehicle.kind == Kind.ROBOT_TRACTOR else ""
    for (kind, field_id, day, task_id), delta in run.deltas.items():
        # A delta exists only once a step added to it, so it has its times.
        assert delta.started_at is not None and delta.ended_at is not None
        lookup = {"vehicle": vehicle, "kind": kind}
        if kind == RecordKind.DAY:
            lookup |= {"field_id": field_id, "day": day}
        else:
            lookup |= {"task_id": task_id}
        record = WorkRecord.objects.filter(**lookup).first()
        if record is None:
            record = WorkRecord(
                **(lookup | {"field_id": field_id, "day": day}),
                farm_id=vehicle.farm_id,
                implement=vehicle.implement_name,
                implement_width_m=delta.width_m,
                driver=driver,
                started_at=delta.started_at,
                ended_at=delta.ended_at,
            )
        elif record.field_id is None and field_id is not None:
            record.field_id = field_id
        record.started_at = min(record.started_at, delta.started_at)
        record.ended_at = max(record.ended_at, delta.ended_at)
        record.distance_m += delta.distance_m
        record.worked_distance_m += delta.worked_distance_m
        record.working_s += delta.working_s
        record.worked_m2 += delta.worked_m2
        record.overlap_m2 += delta.overlap_m2
        record.battery_used_pct += delta.battery_used_pct
        record.working_inferred |= delta.inferred
        record.save()


def _save_swaths(run: Run, by_id: dict[int, FieldFrame]) -> None:
    vehicle = run.vehicle
    for (field_id, day, task_id), lines in run.lines.items():
        where = by_id[field_id]
        pieces = [
            LineString(points).buffer(width / 2, cap_style="flat", join_style="round")
            for points, width in lines
        ]
        swath = unary_union(pieces).intersection(where.shape_xy)
        if swath.is_empty:
            continue
        lonlat = where.to_lonlat(swath.simplify(0.05))
        WorkSwath.objects.create(
            farm_id=vehicle.farm_id,
            vehicle=vehicle,
            field_id=field_id,
            task_id=task_id,
            day=day,
            polygon=mapping(lonlat),
        )
