"""Farm-wide jobs (e-mail notifications) and the one way every job is sent.

Jobs take ids, speak JSON and are sent when the transaction commits, so a
worker never looks for a row that is not there yet or was rolled back.
"""

import logging
import smtplib
from functools import partial

from celery import shared_task
from django.db import transaction

from fleet.notifications import send_event_email
from vehicles.models import Event

log = logging.getLogger(__name__)


def send_on_commit(job, *args) -> None:
    """Queue `job(*args)` when the current transaction commits.

    robust: a broker that is down (or, in-process, a job that fails) is logged and
    never turns the request that caused it into an error after its data committed.
    """
    transaction.on_commit(partial(job.delay, *args), robust=True)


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
