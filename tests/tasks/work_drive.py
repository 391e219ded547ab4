"""A vehicle's samples over a field, made up: rows up and down with turns outside the
field, as a robot on a coverage plan reports them."""

import math
import random
from datetime import datetime, timedelta

from shapely.geometry import shape

from fleet.geo import UtmFrame
from vehicles.models import TelemetrySample


def field_frame(field) -> tuple[UtmFrame, tuple[float, float, float, float]]:
    polygon = shape(field.boundary)
    frame = UtmFrame.around(polygon.centroid.y, polygon.centroid.x)
    xs, ys = zip(*(frame.to_xy(lat, lon) for lon, lat in polygon.exterior.coords), strict=True)
    return frame, (min(xs), min(ys), max(xs), max(ys))


def rows_drive(
    field,
    width_m: float,
    *,
    step_m: float = 1.0,
    first_row: int = 0,
    rows: int | None = None,
    shift_m: float = 0.0,
    report_working: bool = True,
    noise_m: float = 0.0,
) -> list[dict]:
    """Points (lat, lon, heading, working) along north-south rows `width_m` apart,
    the first one `width_m / 2 + shift_m` in from the west edge."""
    frame, (x0, y0, x1, y1) = field_frame(field)
    jitter = random.Random(7)
    count = rows if rows is not None else int((x1 - x0) // width_m)
    points = []
    for row in range(first_row, first_row + count):
        x = x0 + width_m / 2 + shift_m + row * width_m
        up = row % 2 == 0
        n = max(1, math.ceil((y1 - y0) / step_m))
        for k in range(n + 1):
            y = y0 + (y1 - y0) * (k / n if up else 1 - k / n)
            dx, dy = jitter.gauss(0, noise_m), jitter.gauss(0, noise_m)
            points.append(_point(frame, x + dx, y + dy, 0.0 if up else 180.0, True, report_working))
        # A turn outside the field, implement up: half a circle to the next row.
        edge = y1 if up else y0
        for k in range(1, 8):
            angle = math.pi * k / 8
            tx = x + width_m / 2 - width_m / 2 * math.cos(angle)
            ty = edge + (1 if up else -1) * width_m / 2 * math.sin(angle)
            points.append(_point(frame, tx, ty, 90.0, False, report_working))
    return points


def _point(frame, x, y, heading, working, report_working) -> dict:
    lat, lon = frame.to_latlon(x, y)
    point = {"lat": lat, "lon": lon, "heading": heading}
    if report_working:
        point["working"] = working
    return point


def store(
    vehicle,
    points: list[dict],
    start: datetime,
    *,
    every_s: float = 0.2,
    boot="boot-1",
    seq0: int = 0,
    battery0: float = 90.0,
    task_id: int | None = None,
) -> datetime:
    """Store the points as samples `every_s` apart from `start`; the time after the last."""
    rows = []
    for n, point in enumerate(points):
        extras = {}
        if "working" in point:
            extras["working"] = point["working"]
        if task_id is not None:
            extras["task_id"] = task_id
        rows.append(
            TelemetrySample(
                vehicle=vehicle,
                boot_id=boot,
                seq=seq0 + n,
                t=start + timedelta(seconds=n * every_s),
                lat=point["lat"],
                lon=point["lon"],
                heading=point["heading"],
                speed=1.0 / every_s,
                battery=battery0 - n * 0.001,
                state="following_waypoints",
                extras=extras,
            )
        )
    TelemetrySample.objects.bulk_create(rows)
    return start + timedelta(seconds=len(points) * every_s)
