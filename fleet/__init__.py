"""The Django project and the farm's own records (the ground floor)."""

from fleet.celery import app as celery_app

__all__ = ["celery_app"]
