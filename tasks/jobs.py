"""Task jobs: coverage planning for large fields and the leader-follower session analysis.

Both run on the heavy queue (settings.CELERY_TASK_ROUTES), so a long plan never
delays the liveness sweep or an e-mail.
"""

import uuid
from dataclasses import asdict

import orjson
from celery import shared_task
from celery.exceptions import SoftTimeLimitExceeded
from django.contrib.auth import get_user_model
from django.core.cache import cache
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.db import OperationalError

from fleet.jobs import send_heavy_on_commit, send_on_commit
from fleet.models import Field
from tasks import coverage_bounds, imports
from tasks.formats import FileProblem
from tasks.imports import CoverageRequest
from tasks.models import FINISHED_STATES, State, Task
from vehicles.commands import Command

PROGRESS_TTL_S = 24 * 3600
PROGRESS_STEP = 0.02  # fewer cache writes: a plan reports progress often


# --- coverage planning -------------------------------------------------------------


def start_coverage_plan(*, field: Field, request: CoverageRequest, by=None) -> str:
    """Queue a plan for `field`; the id to poll with coverage_progress()."""
    job_id = uuid.uuid4().hex
    _set_progress(job_id, state="queued", progress=0.0, field_id=field.id)
    args = (job_id, field.id, asdict(request), by.id if by else None)
    send_heavy_on_commit(plan_coverage_job, *args)
    return job_id


def coverage_progress(job_id: str) -> dict | None:
    """{"state", "progress", "field_id", "route_id"?, "error"?} or None if unknown."""
    return cache.get(_progress_key(job_id))


@shared_task(
    autoretry_for=(OperationalError,),
    retry_backoff=True,
    max_retries=2,
    soft_time_limit=600,
    time_limit=660,
    ignore_result=True,
)
def plan_coverage_job(job_id: str, field_id: int, request: dict, user_id: int | None) -> None:
    """Plan a field's coverage (tasks.coverage via tasks.imports), progress in the cache."""
    field = Field.objects.select_related("farm").filter(pk=field_id).first()
    if field is None:
        _set_progress(
            job_id, state="failed", progress=0.0, field_id=field_id, error="the field is gone"
        )
        return
    by = get_user_model().objects.filter(pk=user_id).first() if user_id else None
    try:
        route, plan = imports.plan_field_coverage(
            field=field,
            request=CoverageRequest(**request),
            by=by,
            on_progress=_reporter(job_id, field_id),
            bounds=coverage_bounds.bounds_for(field, in_request=False),
        )
    except (ValueError, SoftTimeLimitExceeded, FileProblem) as problem:
        error = str(problem) or "the plan took too long"
        _set_progress(job_id, state="failed", progress=0.0, field_id=field_id, error=error)
        return
    _set_progress(
        job_id,
        state="done",
        progress=1.0,
        field_id=field_id,
        route_id=route.id if route else None,
        coverage_pct=plan.coverage_pct,
        warnings=plan.warnings,
    )


def _reporter(job_id: str, field_id: int):
    last = [-1.0]

    def report(fraction: float) -> None:
        if fraction - last[0] >= PROGRESS_STEP or fraction >= 1.0:
            last[0] = fraction
            _set_progress(job_id, state="running", progress=round(fraction, 3), field_id=field_id)

    return report


def _progress_key(job_id: str) -> str:
    return f"coverage-plan:{job_id}"


def _set_progress(job_id: str, **state) -> None:
    cache.set(_progress_key(job_id), state, timeout=PROGRESS_TTL_S)


# --- session analysis of a leader-follower task -----------------------------------


def after_task_finished(task: Task) -> None:
    """Called by tasks.services when a task ends. A Follow leader session usually ends
    with Stop or a new command, so any ended session that had started is analysed."""
    ran = task.state in (State.SUCCEEDED, State.FAILED) or task.started_at is not None
    if task.kind == Command.FOLLOW_LEADER and ran and task.state in FINISHED_STATES:
        send_on_commit(render_session_analysis, task.id)


def analysis_path(task_id: int) -> str:
    return f"analysis/task-{task_id}.json"


@shared_task(soft_time_limit=300, time_limit=360, ignore_result=True)
def render_session_analysis(task_id: int) -> str | None:
    """Run the session analysis of a finished leader-follower task and store its result.

    tasks.analysis.analyse_session(task) gives a JSON-able dict (figures of merit, or
    why there are none) and warms its cache, so the analysis page opens at once.
    """
    # Imported here: the analysis brings matplotlib, which only the worker needs.
    from tasks.analysis import analyse_session

    task = Task.objects.select_related("vehicle", "leader").filter(pk=task_id).first()
    if task is None:
        return None
    result = analyse_session(task)
    path = analysis_path(task_id)
    if default_storage.exists(path):
        default_storage.delete(path)
    return default_storage.save(path, ContentFile(orjson.dumps(result)))


# --- work records ------------------------------------------------------------------


@shared_task(soft_time_limit=50, time_limit=60, ignore_result=True)
def update_work() -> int:
    """The work records, worked-area rasters and swath pieces from the samples stored
    since the last run (tasks.work.tracker); periodic, see fleet.celery."""
    from tasks.work.tracker import update_all

    return update_all()
