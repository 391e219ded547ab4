"""Vehicle jobs: the liveness sweep, telemetry retention and the hourly track pieces (all
periodic, see fleet.celery)."""

from datetime import datetime, timedelta

from celery import shared_task
from django.core.cache import cache
from django.utils import timezone

from vehicles import liveness, retention, track_hours

THINNED_UNTIL = "telemetry:thinned-until"
# Late backlogs (a vehicle that was out of reach for days) land behind the watermark;
# going back a day each night catches most of them at little cost.
THIN_OVERLAP = timedelta(days=1)
# The long periodic jobs retry a lost connection with back-off; the next run redoes the rest.
RETRIED = {
    "autoretry_for": (OSError,),
    "retry_backoff": True,
    "max_retries": 3,
    "ignore_result": True,
}


@shared_task(soft_time_limit=20, time_limit=30, ignore_result=True)
def sweep_liveness() -> int:
    """Mark silent vehicles offline; frequent and cheap, so no retries: the next one runs."""
    return len(liveness.sweep())


@shared_task(**RETRIED, soft_time_limit=3000, time_limit=3600)
def thin_telemetry() -> int:
    """Drop the months past TELEMETRY_KEEP_MONTHS (on PostgreSQL, whole partitions; and
    the months ahead made), then thin raw telemetry past TELEMETRY_RAW_DAYS, from where
    the last run stopped."""
    now = timezone.now()
    retention.drop_old_months(now)
    since = cache.get(THINNED_UNTIL)
    since = datetime.fromisoformat(since) - THIN_OVERLAP if since else None
    deleted = retention.thin(now=now, since=since)
    # Without Redis the cache is per process: a missing mark only means a full pass.
    cache.set(THINNED_UNTIL, retention.raw_cutoff(now).isoformat(), timeout=None)
    return deleted


@shared_task(**RETRIED, soft_time_limit=240, time_limit=290)
def build_track_hours() -> int:
    """Each vehicle's track of the hours that closed, simplified for the map, and the
    pieces a late backlog made stale rebuilt (vehicles.track_hours)."""
    return track_hours.build_due()
