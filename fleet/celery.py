"""Celery for jobs that must leave the request; Redis is the broker in production.

Without REDIS_URL the settings make Celery run every job in-process
(task_always_eager), so the embedded default needs no broker; the periodic
jobs then run from `manage.py run_jobs`, which reads the same schedule below.

Jobs live in each app's `jobs.py` (fleet.jobs, vehicles.jobs, tasks.jobs): they
take ids, speak JSON, call the domain code and are sent with on_commit.
"""

import os

from celery import Celery
from celery.schedules import crontab

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "fleet.settings")

app = Celery("fleet")
app.config_from_object("django.conf:settings", namespace="CELERY")
app.autodiscover_tasks(related_name="jobs")

# The hourly track pieces (vehicles.track_hours): an hour's piece is built within this
# long of the hour closing, and a late backlog's hours are rebuilt as soon.
TRACK_HOURS_INTERVAL_S = 300.0
# The work records and the map's swath layer follow the vehicles this closely.
WORK_INTERVAL_S = 2.0


def beat_schedule(sweep_interval_s: float) -> dict:
    """The periodic jobs, in code so every deployment runs the same ones."""
    return {
        "liveness-sweep": {
            "task": "vehicles.jobs.sweep_liveness",
            "schedule": sweep_interval_s,
            # A sweep that waited longer than its interval is stale: the next one covers it.
            "options": {"expires": max(sweep_interval_s, 1.0)},
        },
        "track-hours": {
            "task": "vehicles.jobs.build_track_hours",
            "schedule": TRACK_HOURS_INTERVAL_S,
            "options": {"expires": TRACK_HOURS_INTERVAL_S},
        },
        "work-records": {
            "task": "tasks.jobs.update_work",
            "schedule": WORK_INTERVAL_S,
            "options": {"expires": WORK_INTERVAL_S},
        },
        "thin-telemetry": {
            "task": "vehicles.jobs.thin_telemetry",
            "schedule": crontab(hour=3, minute=17),
        },
    }


@app.on_after_configure.connect
def _schedule(sender, **kwargs) -> None:
    from django.conf import settings

    sender.conf.beat_schedule = beat_schedule(settings.LIVENESS_SWEEP_INTERVAL)
