"""A vehicle's recorded track over a time range: thinned for the map, or every point as GPX."""

from collections.abc import Iterator
from datetime import datetime
from xml.sax.saxutils import escape

import numpy as np
from django.db.models import CharField, Func
from django.utils import timezone
from django.utils.text import slugify

from fleet.xml_text import xml_text
from vehicles import track_hours
from vehicles.models import TelemetrySample, Vehicle, iso_ms
from vehicles.track_hours import SIMPLIFY_START_DEG, Points

__all__ = ["SIMPLIFY_START_DEG", "gpx", "track"]

# Rows per fetch of the GPX export, and points per chunk it sends.
GPX_ROWS, GPX_POINTS = 5000, 2000


def track(
    vehicle: Vehicle, start: datetime | None, end: datetime | None, max_points: int = 5000
) -> list[dict]:
    """At most `max_points` points (lat, lon, t), the shape kept by simplification.

    Closed hours come from their pieces (vehicles.track_hours: simplified at the finest
    tolerance, clipped to the range at its edges), the open hour from the raw samples;
    the range's own first and last sample are always among the points. A range of at
    most `max_points` samples is answered with every sample.
    """
    samples = TelemetrySample.objects.for_track(vehicle, start, end)
    ends = samples.values_list("t", "lat", "lon")
    first, last = ends.first(), ends.last()
    if first is None or last is None:
        return []
    points, count = _points(vehicle.id, first, last)
    if count <= max_points:
        return [{"t": iso_ms(t), "lat": lat, "lon": lon} for t, lat, lon in ends]
    if len(points) > max_points:
        coords = np.column_stack((points.lon, points.lat))
        points = points.take(track_hours.simplified_indexes(coords, max_points))
    return points.as_json()


def _points(vehicle_id: int, first: tuple, last: tuple) -> tuple[Points, int]:
    """The track from the first sample to the last at the finest tolerance, and at most
    how many samples that stretch holds (whole hours counted at the edges)."""
    start, end = first[0], last[0]
    closed = track_hours.closed_until(timezone.now())
    until = min(closed, track_hours.hour_of(end) + track_hours.HOUR)
    parts = track_hours.pieces_between(vehicle_id, track_hours.hour_of(start), until)
    count = sum(n for _, n in parts)
    stretch = [points for points, _ in parts]
    if end >= closed:  # the open hour, from its raw samples
        raw = TelemetrySample.objects.for_track(vehicle_id, max(start, closed), end)
        points, n = track_hours.simplified_samples(raw)
        stretch.append(points)
        count += n
    joined = Points.join(stretch).between(start, end)
    # The range's ends exactly: a piece clipped mid-hour starts at its first kept point.
    edges = [_one(first), joined, _one(last)]
    if len(joined) and joined.ms[0] == edges[0].ms[0] and joined.lat[0] == first[1]:
        edges[0] = Points.empty()
    if len(joined) and joined.ms[-1] == edges[2].ms[0] and joined.lat[-1] == last[1]:
        edges[2] = Points.empty()
    return Points.join(edges), count


def _one(row: tuple) -> Points:
    t, lat, lon = row
    return Points(np.array([track_hours.epoch_ms(t)], np.int64), np.array([lat]), np.array([lon]))


def gpx(vehicle: Vehicle, start: datetime | None, end: datetime | None) -> Iterator[bytes]:
    """Every recorded position in the range as a GPX track, in chunks: rows are read a
    few thousand at a time and written as they come, so memory stays small for any
    range. GPX 1.0, because 1.1 dropped a track point's <speed>: a driven track with
    its speeds can be uploaded again as a route to follow."""
    name = escape(xml_text(vehicle.name))
    yield (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<gpx version="1.0" creator="Farm fleet manager" '
        'xmlns="http://www.topografix.com/GPX/1/0">\n'
        f"<name>{name}</name>\n"
        f"<trk><name>{name}</name><trkseg>\n"
    ).encode()
    rows = (
        TelemetrySample.objects.for_track(vehicle, start, end)
        .values_list(IsoMs("t"), "lat", "lon", "speed")
        .iterator(chunk_size=GPX_ROWS)
    )
    chunk: list[str] = []
    for t, lat, lon, speed in rows:
        # GPX speeds are never negative: a robot reversing reports its speed below 0.
        moving = "" if speed is None else f"<speed>{abs(speed)!r}</speed>"
        chunk.append(f'<trkpt lat="{lat!r}" lon="{lon!r}"><time>{t}</time>{moving}</trkpt>\n')
        if len(chunk) == GPX_POINTS:
            yield "".join(chunk).encode()
            chunk.clear()
    chunk.append("</trkseg></trk>\n</gpx>\n")
    yield "".join(chunk).encode()


class IsoMs(Func):
    """A time as ISO 8601 UTC with milliseconds, written by the database: a datetime per
    row was most of the export's time (psycopg parses them in Python)."""

    output_field = CharField()

    def as_sqlite(self, compiler, connection, **extra):
        # '%' twice: once for the template, once for the driver's parameters.
        spec = "%%%%Y-%%%%m-%%%%dT%%%%H:%%%%M:%%%%fZ"
        return self.as_sql(
            compiler, connection, **extra, template=f"strftime('{spec}', %(expressions)s)"
        )

    def as_postgresql(self, compiler, connection, **extra):
        return self.as_sql(
            compiler,
            connection,
            **extra,
            template=(
                "to_char(%(expressions)s AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')"
            ),
        )


def gpx_filename(vehicle: Vehicle, start: datetime | None) -> str:
    day = f"-{start:%Y%m%d-%H%M}" if start else ""
    return f"{slugify(vehicle.name) or 'track'}{day}.gpx"
