"""manage.py run_jobs: the periodic jobs in this process, for the embedded default.

Without REDIS_URL there is no broker for `celery beat` to send to, so this runs
the same schedule (fleet.celery.beat_schedule) itself: each job is called here
when it is due. `make demo` starts it beside the server. With Redis, run
`celery -A fleet beat` and a worker instead.
"""

import logging
import time
from datetime import datetime

from celery.schedules import maybe_schedule
from django.core.management.base import BaseCommand
from django.db import close_old_connections
from django.utils import timezone

from fleet.celery import app

log = logging.getLogger(__name__)
MAX_NAP_S = 1.0


class Command(BaseCommand):
    help = "Run the periodic jobs (liveness sweep, track pieces, telemetry retention) in-process."

    def add_arguments(self, parser) -> None:
        parser.add_argument("--once", action="store_true", help="run every job once now and exit")

    def handle(self, *args, once: bool = False, **options) -> None:
        app.loader.import_default_modules()
        entries = {
            name: (entry["task"], maybe_schedule(entry["schedule"], app=app))
            for name, entry in app.conf.beat_schedule.items()
        }
        if once:
            for name, (task, _) in entries.items():
                self._run(name, task)
            return
        self.stdout.write(f"run_jobs: {', '.join(entries)} (Ctrl-C stops)")
        try:
            self._loop(entries)
        except KeyboardInterrupt:
            pass

    def _loop(self, entries: dict) -> None:
        # Interval jobs are due at once; a daily job waits for its hour, as beat does.
        last: dict[str, datetime] = {name: timezone.now() for name in entries}
        for name, (_, schedule) in entries.items():
            if not hasattr(schedule, "hour"):
                last[name] = datetime.min.replace(tzinfo=timezone.get_current_timezone())
        while True:
            nap = MAX_NAP_S
            for name, (task, schedule) in entries.items():
                due, next_s = schedule.is_due(last[name])
                if due:
                    last[name] = timezone.now()
                    # A long-lived process: drop connections the database has closed.
                    close_old_connections()
                    self._run(name, task)
                nap = min(nap, next_s)
            time.sleep(max(nap, 0.05))

    def _run(self, name: str, task: str) -> None:
        result = app.tasks[task].apply()
        if result.failed():
            log.error("job %s (%s) failed:\n%s", name, task, result.traceback)
