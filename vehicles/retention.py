"""Telemetry retention: raw samples for TELEMETRY_RAW_DAYS, then one per second;
whole months past TELEMETRY_KEEP_MONTHS dropped.

Vehicles report at 5-10 Hz while moving; after the raw period each vehicle
keeps the first sample of every second, and always the first and last sample
of every task (where the track of a task begins and ends), so seasons of
records stay small enough to keep and every task's track still has its ends.
On PostgreSQL a month past the kept ones is one partition dropped at once
(vehicles/partitions.py); SQLite deletes it in batches.
"""

from datetime import UTC, date, datetime, timedelta

from django.conf import settings
from django.db.models import F, Min, Window
from django.db.models.functions import Coalesce, RowNumber, Trunc
from django.utils import timezone

from tasks.models import Task
from vehicles import partitions
from vehicles.models import TelemetrySample

CHUNK = timedelta(days=1)  # one day of one vehicle at a time keeps memory bounded
DELETE_BATCH = 2000


def raw_cutoff(now=None) -> datetime:
    """Samples older than this are thinned."""
    return (now or timezone.now()) - timedelta(days=settings.TELEMETRY_RAW_DAYS)


def thin(*, now=None, since: datetime | None = None) -> int:
    """Thin every vehicle's samples between `since` (or the oldest) and the cutoff."""
    cutoff = raw_cutoff(now)
    old = TelemetrySample.objects.filter(t__lt=cutoff)
    if since is not None:
        old = old.filter(t__gte=since)
    deleted = 0
    for vehicle_id, oldest in (
        old.values("vehicle_id").annotate(oldest=Min("t")).values_list("vehicle_id", "oldest")
    ):
        deleted += thin_vehicle(vehicle_id, oldest, cutoff)
    return deleted


def thin_vehicle(vehicle_id: int, start: datetime, cutoff: datetime) -> int:
    keep = task_ends(vehicle_id, start, cutoff)
    deleted = 0
    while start < cutoff:
        end = min(start + CHUNK, cutoff)
        deleted += _thin_span(vehicle_id, start, end, keep)
        start = end
    return deleted


def _thin_span(vehicle_id: int, start: datetime, end: datetime, keep: set[int]) -> int:
    ranked = TelemetrySample.objects.filter(vehicle_id=vehicle_id, t__gte=start, t__lt=end)
    ranked = ranked.annotate(
        rank=Window(
            RowNumber(), partition_by=[Trunc("t", "second")], order_by=[F("t").asc(), F("id").asc()]
        )
    )
    extra = [pk for pk in ranked.filter(rank__gt=1).values_list("id", flat=True) if pk not in keep]
    for at in range(0, len(extra), DELETE_BATCH):
        TelemetrySample.objects.filter(pk__in=extra[at : at + DELETE_BATCH]).delete()
    return len(extra)


def task_ends(vehicle_id: int, start: datetime, cutoff: datetime) -> set[int]:
    """Ids of the first and last sample of each of the vehicle's tasks in the span."""
    tasks = (
        Task.objects.filter(vehicle_id=vehicle_id)
        .annotate(began=Coalesce("started_at", "sent_at", "created_at"))
        .filter(began__lt=cutoff)
        .exclude(finished_at__lt=start)
        .values_list("began", "finished_at")
    )
    keep: set[int] = set()
    for began, finished in tasks:
        during = TelemetrySample.objects.filter(vehicle_id=vehicle_id, t__gte=began)
        if finished is not None:
            during = during.filter(t__lte=finished)
        for order in (("t", "id"), ("-t", "-id")):
            first = during.order_by(*order).values_list("id", flat=True).first()
            if first is not None:
                keep.add(first)
    return keep


def keep_from(now=None) -> date | None:
    """The first day of the oldest month kept, or None when every month is kept."""
    months = settings.TELEMETRY_KEEP_MONTHS
    if not months:
        return None
    month = partitions.month_start(now or timezone.now())
    for _ in range(months):
        month = date(month.year - (month.month == 1), (month.month - 2) % 12 + 1, 1)
    return month


def drop_old_months(now=None) -> int:
    """Telemetry of the months before keep_from(), the samples removed: on PostgreSQL
    their partitions are dropped whole, with SQLite deleted in batches. On PostgreSQL
    it also makes the months ahead."""
    cutoff = keep_from(now)
    if partitions.is_partitioned():
        partitions.ensure_months(now)
        return partitions.drop_months_before(cutoff) if cutoff else 0
    if cutoff is None:
        return 0
    moment = datetime(cutoff.year, cutoff.month, 1, tzinfo=UTC)
    deleted = 0
    while True:
        ids = list(
            TelemetrySample.objects.filter(t__lt=moment).values_list("id", flat=True)[:DELETE_BATCH]
        )
        if not ids:
            return deleted
        deleted += TelemetrySample.objects.filter(pk__in=ids).delete()[0]
