"""Each vehicle's track as pieces simplified in advance, one per closed hour (TrackHour).

A day at 10 Hz is 864,000 samples, and reading them costs more than the map may wait
(issue 8: 300 ms). So each hour, once closed, is simplified at the map's finest
tolerance (SIMPLIFY_START_DEG, about 0.2 m) and kept with each kept point's time; a
track query (vehicles.tracks) reads a day as 24 small pieces and only the hour that is
still open from the raw samples.

- An hour is closed GRACE after its end (reports in flight, agents' batches).
- The periodic job (`build_due`, vehicles.jobs.build_track_hours, every 5 minutes)
  builds the hours that closed lately for the vehicles that reported lately, and
  rebuilds any hour whose piece no longer matches the table: a late backlog (a vehicle
  that was out of reach) is found by the ids of the samples stored since its previous
  run, however old the hour they land in; a run that has no mark of its previous one
  (the first, or the cache was lost) compares the pieces' sample counts with the table
  over the last RECHECK instead.
- A track query that finds a closed hour without a piece builds it there and then:
  reading that hour raw would cost the same, and the next query finds it. The pieces
  make queries fast; no answer depends on the job having run.
- `samples_stored(vehicle_id, times)` is for ingest, if a backlog should reach the map
  before the job's next run: it drops the pieces of the closed hours those samples
  land in (no query at all when none is that old).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import numpy as np
from django.core.cache import cache
from django.db import DatabaseError, connection, transaction
from django.db.models import Max, Q
from django.db.models.functions import Trunc
from django.utils import timezone
from shapely import LineString

from vehicles.models import TelemetrySample, TrackHour, Vehicle

log = logging.getLogger(__name__)

# About 0.2 m in degrees of latitude: finer than the map can draw at field zoom.
SIMPLIFY_START_DEG = 2e-6
HOUR = timedelta(hours=1)
GRACE = timedelta(minutes=2)
RECENT = timedelta(hours=3)  # each run checks the hours that closed this lately
RECHECK = timedelta(days=2)  # ...and this far back when it has no mark of the last run
MARK_KEY = "track-hours:seen-id"
# Times of kept samples are fetched by id in chunks below SQLite's parameter limit.
ID_CHUNK = 900

# A piece's points: milliseconds into the hour, latitude, longitude (20 bytes a point).
POINT = np.dtype([("ms", "<u4"), ("lat", "<f8"), ("lon", "<f8")])
EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
MS = timedelta(milliseconds=1)


@dataclass
class Points:
    """A stretch of track: epoch milliseconds, latitudes, longitudes, in time order."""

    ms: np.ndarray
    lat: np.ndarray
    lon: np.ndarray

    @classmethod
    def empty(cls) -> Points:
        return cls(np.empty(0, np.int64), np.empty(0), np.empty(0))

    @classmethod
    def join(cls, parts: Iterable[Points]) -> Points:
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("ms", "lat", "lon")))

    def __len__(self) -> int:
        return len(self.ms)

    def take(self, keep) -> Points:
        return Points(self.ms[keep], self.lat[keep], self.lon[keep])

    def between(self, start: datetime | None, end: datetime | None) -> Points:
        keep = np.ones(len(self), bool)
        if start is not None:
            keep &= self.ms >= epoch_ms(start)
        if end is not None:
            keep &= self.ms <= epoch_ms(end)
        return self if keep.all() else self.take(keep)

    def as_json(self) -> list[dict]:
        """The API's points: {"t", "lat", "lon"}, times ISO 8601 UTC with milliseconds."""
        times = np.datetime_as_string(self.ms.astype("datetime64[ms]"), unit="ms")
        return [
            {"t": f"{t}Z", "lat": lat, "lon": lon}
            for t, lat, lon in zip(
                times.tolist(), self.lat.tolist(), self.lon.tolist(), strict=True
            )
        ]


def epoch_ms(moment: datetime) -> int:
    return (moment - EPOCH) // MS


def hour_of(moment: datetime) -> datetime:
    return moment.astimezone(UTC).replace(minute=0, second=0, microsecond=0)


def closed_until(now: datetime) -> datetime:
    """The hours before this one are closed: a piece is built for them only."""
    return hour_of(now - GRACE)


def hours(first: datetime, until: datetime) -> list[datetime]:
    """The hours from `first` (an hour's start) up to, not including, `until`."""
    found = []
    while first < until:
        found.append(first)
        first += HOUR
    return found


# --- simplification ------------------------------------------------------------------


def simplified_indexes(
    coords: np.ndarray, max_points: int | None = None, tolerance: float = SIMPLIFY_START_DEG
) -> np.ndarray:
    """Indexes of the points (lon, lat) Douglas-Peucker keeps at `tolerance`, the
    tolerance doubled until at most `max_points` are left (if given)."""
    if len(coords) <= 2:
        return np.arange(len(coords))
    line = LineString(coords)
    while True:
        simple = np.asarray(line.simplify(tolerance, preserve_topology=False).coords)
        if max_points is None or len(simple) <= max_points:
            break
        tolerance *= 2
    if len(simple) == 0:  # a vehicle that stood still: its first and last sample
        return np.array([0, len(coords) - 1])
    # Map the kept coordinates back to their samples (simplify keeps original
    # vertices): the last sample at each coordinate, as a dict would, but sorted
    # in numpy rather than hashed tuple by tuple (seconds for a day at 10 Hz).
    points = coords[:, 0] + 1j * coords[:, 1]
    unique, first_from_end = np.unique(points[::-1], return_index=True)
    last_index = len(points) - 1 - first_from_end
    found = np.searchsorted(unique, simple[:, 0] + 1j * simple[:, 1])
    return np.unique(last_index[found])


def simplified_samples(samples) -> tuple[Points, int]:
    """Samples (a queryset in time order) simplified at the finest tolerance, and how
    many there were. Positions come in without their times (a datetime per row was half
    the cost of a day at 10 Hz); only the kept points fetch theirs."""
    rows = np.array(samples.values_list("id", "lon", "lat"), dtype=np.float64).reshape(-1, 3)
    if not len(rows):
        return Points.empty(), 0
    kept = rows[simplified_indexes(rows[:, 1:])]
    ids = kept[:, 0].astype(np.int64).tolist()
    times: dict[int, datetime] = {}
    for first in range(0, len(ids), ID_CHUNK):
        chunk = ids[first : first + ID_CHUNK]
        times.update(TelemetrySample.objects.filter(id__in=chunk).values_list("id", "t"))
    ms = np.array([epoch_ms(times[i]) for i in ids], dtype=np.int64)
    return Points(ms, kept[:, 2].copy(), kept[:, 1].copy()), len(rows)


def _hour_samples(vehicle_id: int, hour: datetime):
    return TelemetrySample.objects.filter(
        vehicle_id=vehicle_id, lat__isnull=False, t__gte=hour, t__lt=hour + HOUR
    ).order_by("t", "id")


# --- pieces ----------------------------------------------------------------------------


def encode(hour: datetime, points: Points) -> bytes:
    packed = np.empty(len(points), POINT)
    packed["ms"] = points.ms - epoch_ms(hour)
    packed["lat"], packed["lon"] = points.lat, points.lon
    return packed.tobytes()


def decode(piece: TrackHour) -> Points:
    packed = np.frombuffer(bytes(piece.points), POINT)
    return Points(
        packed["ms"].astype(np.int64) + epoch_ms(piece.hour),
        packed["lat"].copy(),
        packed["lon"].copy(),
    )


def build(
    vehicle_id: int, closed_hours: Iterable[datetime], *, quiet: bool = False
) -> dict[datetime, tuple[Points, int]]:
    """Build (or rebuild) the pieces of closed hours from the raw samples and store them.

    quiet: a query building what it needs answers even if the pieces cannot be stored
    (the database busy, say); it logs that, and the job builds them later.
    """
    built, pieces, now = {}, [], timezone.now()
    for hour in closed_hours:
        points, count = simplified_samples(_hour_samples(vehicle_id, hour))
        built[hour] = points, count
        pieces.append(
            TrackHour(
                vehicle_id=vehicle_id,
                hour=hour,
                samples=count,
                points=encode(hour, points),
                built_at=now,
            )
        )
    if pieces:
        try:
            with transaction.atomic():
                TrackHour.objects.bulk_create(
                    pieces,
                    update_conflicts=True,
                    unique_fields=["vehicle", "hour"],
                    update_fields=["samples", "points", "built_at"],
                )
        except DatabaseError:
            if not quiet:
                raise
            log.warning("track pieces of vehicle %s not stored", vehicle_id, exc_info=True)
    return built


def pieces_between(vehicle_id: int, first: datetime, until: datetime) -> list[tuple[Points, int]]:
    """The pieces of the closed hours from `first` up to `until`, each with its sample
    count; the missing ones are built here."""
    wanted = hours(first, until)
    stored = {
        p.hour: p
        for p in TrackHour.objects.filter(vehicle_id=vehicle_id, hour__gte=first, hour__lt=until)
    }
    built = build(vehicle_id, [h for h in wanted if h not in stored], quiet=True)
    return [(decode(stored[h]), stored[h].samples) if h in stored else built[h] for h in wanted]


def samples_stored(vehicle_id: int, times: Iterable[datetime], now: datetime | None = None) -> None:
    """For ingest, after it stored samples at `times`: the pieces of closed hours that
    received some are stale, so they are dropped (the next query or run rebuilds them).
    Samples of the open hours, the usual case, cost no query."""
    closed = closed_until(now or timezone.now())
    late = {hour_of(t) for t in times if t < closed}
    if late:
        TrackHour.objects.filter(vehicle_id=vehicle_id, hour__in=late).delete()


# --- the periodic job ------------------------------------------------------------------


def mark_key() -> str:
    """Where the job keeps the highest sample id it has seen (per database)."""
    return f"{MARK_KEY}:{connection.settings_dict['NAME']}"


def build_due(now: datetime | None = None) -> int:
    """Build what closed since the last run and rebuild what a late backlog made stale;
    the number of pieces written."""
    now = now or timezone.now()
    closed = closed_until(now)
    top = TelemetrySample.objects.aggregate(top=Max("id"))["top"] or 0
    key = mark_key()
    mark = cache.get(key)
    if mark is not None and mark["seen"] > top:
        mark = None  # a mark from another database of the same name (restored, recreated)
    since = hour_of(now - (RECENT if mark else RECHECK))
    due: dict[int, set[datetime]] = {}
    # The hours that closed lately, of the vehicles that reported lately: missing, or
    # built from fewer (or more) samples than the table holds now.
    active = Vehicle.objects.filter(Q(last_seen__gte=since) | Q(sample_time__gte=since))
    for vehicle_id in active.values_list("id", flat=True):
        built = dict(
            TrackHour.objects.filter(
                vehicle_id=vehicle_id, hour__gte=since, hour__lt=closed
            ).values_list("hour", "samples")
        )
        for hour in hours(since, closed):
            if built.get(hour) != _hour_samples(vehicle_id, hour).count():
                due.setdefault(vehicle_id, set()).add(hour)
    # Older hours that received samples since the run before last (one run of overlap:
    # a transaction may commit an id lower than one already seen).
    if mark is not None:
        late = (
            TelemetrySample.objects.filter(
                id__gt=mark["previous"], id__lte=top, t__lt=since, lat__isnull=False
            )
            .annotate(hour=Trunc("t", "hour", tzinfo=UTC))
            .values_list("vehicle_id", "hour")
            .distinct()
        )
        for vehicle_id, hour in late:
            due.setdefault(vehicle_id, set()).add(hour)
    written = 0
    for vehicle_id, stale in due.items():
        written += len(build(vehicle_id, sorted(stale)))
    cache.set(key, {"previous": mark["seen"] if mark else top, "seen": top}, timeout=None)
    return written
