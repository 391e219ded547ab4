"""Farm-wide jobs (e-mail notifications) and the one way every job is sent.

Jobs take ids, speak JSON and are sent when the transaction commits, so a
worker never looks for a row that is not there yet or was rolled back.
"""

import logging
import smtplib
from concurrent.futures import ThreadPoolExecutor
from functools import partial

from celery import shared_task
from django.conf import settings
from django.db import close_old_connections, connections, transaction

from fleet.notifications import send_event_email
from vehicles.models import Event

log = logging.getLogger(__name__)


def send_on_commit(job, *args) -> None:
    """Queue `job(*args)` when the current transaction commits.

    robust: a broker that is down (or, in-process, a job that fails) is logged and
    never turns the request that caused it into an error after its data committed.
    """
    transaction.on_commit(partial(job.delay, *args), robust=True)


# Heavy jobs without a broker: one at a time on a thread of the server process, so a
# long one never runs inside the request that asked for it (nor two at once on 2 cores).
_in_process = ThreadPoolExecutor(max_workers=1, thread_name_prefix="heavy-job")


def send_heavy_on_commit(job, *args) -> None:
    """Queue a long `job(*args)` when the current transaction commits: on the heavy
    queue with a broker; without one (the embedded default), on the process's job
    thread. Its progress and outcome are the job's own to record."""
    if not settings.CELERY_TASK_ALWAYS_EAGER:
        send_on_commit(job, *args)
        return
    transaction.on_commit(partial(_in_process.submit, _run_in_process, job, args), robust=True)


def _run_in_process(job, args: tuple) -> None:
    close_old_connections()
    try:
        job(*args)  # a Celery task called directly runs here and now
    except Exception:  # noqa: BLE001 - logged; the thread must go on to the next job
        log.exception("job %s failed", getattr(job, "name", job))
    finally:
        connections.close_all()  # this thread's connection, not left open


@shared_task(
    autoretry_for=(smtplib.SMTPException, OSError),
    retry_backoff=True,
    retry_backoff_max=600,
    max_retries=8,
    soft_time_limit=60,
    time_limit=90,
    ignore_result=True,
)
def notify_event(event_id: int) -> int:
    """E-mail one event to the members who chose its kind."""
    event = Event.objects.select_related("farm").filter(pk=event_id).first()
    if event is None:
        log.info("event %s is gone; nothing to send", event_id)
        return 0
    return send_event_email(event)
