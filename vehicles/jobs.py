"""Vehicle jobs: the liveness sweep and telemetry retention (both periodic, see fleet.celery)."""

from datetime import datetime, timedelta

from celery import shared_task
from django.core.cache import cache
from django.utils import timezone

from vehicles import liveness, retention

THINNED_UNTIL = "telemetry:thinned-until"
# Late backlogs (a vehicle that was out of reach for days) land behind the watermark;
# going back a day each night catches most of them at little cost.
THIN_OVERLAP = timedelta(days=1)


@shared_task(soft_time_limit=20, time_limit=30, ignore_result=True)
def sweep_liveness() -> int:
    """Mark silent vehicles offline; frequent and cheap, so no retries: the next one runs."""
    return len(liveness.sweep())


@shared_task(
    autoretry_for=(OSError,),
    retry_backoff=True,
    max_retries=3,
    soft_time_limit=3000,
    time_limit=3600,
    ignore_result=True,
)
def thin_telemetry() -> int:
    """Thin raw telemetry past TELEMETRY_RAW_DAYS, from where the last run stopped."""
    now = timezone.now()
    since = cache.get(THINNED_UNTIL)
    since = datetime.fromisoformat(since) - THIN_OVERLAP if since else None
    deleted = retention.thin(now=now, since=since)
    # Without Redis the cache is per process: a missing mark only means a full pass.
    cache.set(THINNED_UNTIL, retention.raw_cutoff(now).isoformat(), timeout=None)
    return deleted
