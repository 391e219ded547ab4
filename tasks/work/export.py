"""A work record for a farm-management system: ISOXML TaskData, GeoJSON and CSV.

ISOXML (ISO 11783-10, version 4): the farm (CTR, FRM), the field as a partfield
(PFD) with its boundary (PLN type 1) and the covered area (PLN type 8 "other",
designated "Worked area"), the vehicle as a device (DVC) with its implement as a
device element, and the work as a completed task (TSK) with its time (TIM), the
device allocation and a binary time log (TLG00001.XML/.BIN: time and position of
every sample). Zipped with TASKDATA.XML at its root, as terminals expect.
"""

import csv
import io
import struct
import zipfile
from datetime import UTC, date, datetime

from lxml import etree
from shapely import unary_union
from shapely.geometry import MultiPolygon, Polygon, mapping, shape
from shapely.geometry.base import BaseGeometry

from fleet.shapes import geodesic_area_m2
from tasks.work.models import WorkRecord
from vehicles.models import TelemetrySample, iso_ms

WORKED_AREA = "Worked area"
OTHER = "8"
MAX_LOGGED_SAMPLES = 200_000
ISO_EPOCH = date(1980, 1, 1)
CSV_COLUMNS = [
    "id",
    "kind",
    "day",
    "field",
    "vehicle",
    "implement",
    "implement_width_m",
    "driver",
    "task",
    "started_at",
    "ended_at",
    "worked_area_ha",
    "share_of_field",
    "overlap_ha",
    "distance_m",
    "worked_distance_m",
    "average_working_speed_mps",
    "battery_used_pct",
    "energy_kwh",
    "working_inferred",
]


def covered(record: WorkRecord) -> BaseGeometry:
    """The area the record covered (lon/lat), its swath pieces joined."""
    pieces = [shape(polygon) for polygon in record.swaths().values_list("polygon", flat=True)]
    joined = unary_union(pieces) if pieces else Polygon()
    return joined.buffer(0) if not joined.is_valid else joined


def _polygons(geometry: BaseGeometry) -> list[Polygon]:
    if isinstance(geometry, Polygon):
        return [] if geometry.is_empty else [geometry]
    if isinstance(geometry, MultiPolygon):
        return list(geometry.geoms)
    return [g for g in getattr(geometry, "geoms", []) if isinstance(g, Polygon)]


def _value(value):
    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, datetime):
        return iso_ms(value)
    if isinstance(value, date):
        return value.isoformat()
    return value


def properties(record: WorkRecord) -> dict:
    row = {
        "id": record.id,
        "kind": record.kind,
        "day": record.day,
        "field": record.field.name if record.field else None,
        "vehicle": record.vehicle.name,
        "implement": record.implement,
        "implement_width_m": record.implement_width_m,
        "driver": record.driver,
        "task": record.task_id,
        "started_at": record.started_at,
        "ended_at": record.ended_at,
        "worked_area_ha": record.worked_area_ha,
        "share_of_field": record.share_of_field,
        "overlap_ha": record.overlap_ha,
        "distance_m": record.distance_m,
        "worked_distance_m": record.worked_distance_m,
        "average_working_speed_mps": record.average_working_speed_mps,
        "battery_used_pct": record.battery_used_pct,
        "energy_kwh": record.energy_kwh,
        "working_inferred": record.working_inferred,
    }
    return {name: _value(value) for name, value in row.items()}


def as_geojson(record: WorkRecord) -> dict:
    area = covered(record)
    props = properties(record) | {"covered_ha": round(geodesic_area_m2(area) / 10_000, 6)}
    geometry = mapping(MultiPolygon(_polygons(area)))
    return {
        "type": "FeatureCollection",
        "features": [{"type": "Feature", "geometry": geometry, "properties": props}],
    }


def as_csv(records) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=CSV_COLUMNS, lineterminator="\r\n")
    writer.writeheader()
    for record in records:
        writer.writerow({k: "" if v is None else v for k, v in properties(record).items()})
    return out.getvalue()


# --- ISOXML --------------------------------------------------------------------------


def as_isoxml(record: WorkRecord) -> bytes:
    """The record as a zipped ISOXML TaskData."""
    samples = _logged_samples(record)
    root = _taskdata(record, samples)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("TASKDATA.XML", _xml(root))
        archive.writestr("TLG00001.XML", _xml(_time_log_header()))
        archive.writestr("TLG00001.BIN", _time_log(samples))
    return out.getvalue()


def _xml(element: etree._Element) -> bytes:
    return etree.tostring(element, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _sub(parent: etree._Element, tag: str, **attributes) -> etree._Element:
    return etree.SubElement(parent, tag, {k: str(v) for k, v in attributes.items()})


def _time(moment: datetime) -> str:
    return moment.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S")


def _taskdata(record: WorkRecord, samples: list[tuple]) -> etree._Element:
    farm, vehicle = record.farm, record.vehicle
    root = etree.Element(
        "ISO11783_TaskData",
        VersionMajor="4",
        VersionMinor="2",
        ManagementSoftwareManufacturer="Farm fleet manager",
        ManagementSoftwareVersion="1",
        DataTransferOrigin="1",
    )
    _sub(root, "CTR", A="CTR1", B=farm.name)
    _sub(root, "FRM", A="FRM1", B=farm.name, I="CTR1")
    field_name = record.field.name if record.field else "no field"
    boundary = shape(record.field.boundary) if record.field else Polygon()
    pfd = _sub(
        root, "PFD", A="PFD1", C=field_name, D=round(geodesic_area_m2(boundary)), E="CTR1", F="FRM1"
    )
    for polygon in _polygons(boundary):
        _polygon(pfd, polygon, "1", field_name)
    for polygon in _polygons(covered(record)):
        _polygon(pfd, polygon, OTHER, f"{WORKED_AREA} {record.day.isoformat()}")
    dvc = _sub(
        root,
        "DVC",
        A="DVC-1",
        B=vehicle.name,
        D="A000860020800001",
        F="FF000000000000",
        G="FF000000006E6F",
    )
    _sub(dvc, "DET", A="DET-1", B="1", C="1", D=vehicle.name, E="0", F="0")
    implement = record.implement or f"implement {record.implement_width_m:g} m"
    _sub(dvc, "DET", A="DET-2", B="2", C="2", D=implement, E="1", F="1")
    designator = f"{vehicle.name} on {field_name} {record.day.isoformat()}"
    if record.task_id:
        designator = f"task {record.task_id}: {designator}"
    tsk = _sub(root, "TSK", A="TSK1", B=designator, C="CTR1", D="FRM1", E="PFD1", G="4")
    _sub(tsk, "TIM", A=_time(record.started_at), B=_time(record.ended_at), D="4")
    _sub(tsk, "DAN", A="A000860020800001", C="DVC-1")
    if samples:
        _sub(tsk, "TLG", A="TLG00001", C="1")
    return root


def _polygon(pfd: etree._Element, polygon: Polygon, kind: str, name: str) -> None:
    pln = _sub(pfd, "PLN", A=kind, B=name, C=round(geodesic_area_m2(polygon)))
    for ring_kind, ring in [("1", polygon.exterior), *(("2", r) for r in polygon.interiors)]:
        lsg = _sub(pln, "LSG", A=ring_kind)
        for lon, lat in ring.coords:
            _sub(lsg, "PNT", A="2", C=f"{lat:.9f}", D=f"{lon:.9f}")


def _time_log_header() -> etree._Element:
    # Empty attributes are logged per record in the binary file, in this order.
    tim = etree.Element("TIM", A="", D="4")
    _sub(tim, "PTN", A="", B="", D="")
    return tim


def _logged_samples(record: WorkRecord) -> list[tuple]:
    rows = TelemetrySample.objects.for_track(
        record.vehicle, record.started_at, record.ended_at
    ).values_list("t", "lat", "lon")
    return list(rows[:MAX_LOGGED_SAMPLES])


def _time_log(samples: list[tuple]) -> bytes:
    """Per sample: ms since midnight and days since 1980 (the TIM start), north and
    east in 1e-7 degrees, the GNSS status (1: a fix) and no data log values."""
    out = bytearray()
    for t, lat, lon in samples:
        t = t.astimezone(UTC)
        midnight_ms = ((t.hour * 60 + t.minute) * 60 + t.second) * 1000 + t.microsecond // 1000
        days = (t.date() - ISO_EPOCH).days
        out += struct.pack("<IHiiBB", midnight_ms, days, round(lat * 1e7), round(lon * 1e7), 1, 0)
    return bytes(out)
