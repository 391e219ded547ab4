"""Celery for jobs that must leave the request; Redis is the broker in production.

Without REDIS_URL the settings make Celery run every job in-process
(task_always_eager), so the embedded default needs no broker.
"""

import os

from celery import Celery

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "fleet.settings")

app = Celery("fleet")
app.config_from_object("django.conf:settings", namespace="CELERY")
app.autodiscover_tasks()
