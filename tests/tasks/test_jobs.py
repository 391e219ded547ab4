"""Task jobs: coverage planning with progress, and the session analysis shell."""

import sys
import time
import types

import orjson
import pytest
from django.core.files.storage import default_storage
from django.db import transaction

from tasks import jobs, services
from tasks.imports import CoverageRequest
from tasks.models import Route, State


@pytest.fixture(autouse=True)
def media(settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path


def wait_for_end(job_id: str, timeout_s: float = 60.0) -> dict:
    """The job's progress once it has ended (it runs on the process's job thread)."""
    deadline = time.monotonic() + timeout_s
    while (progress := jobs.coverage_progress(job_id))["state"] not in ("done", "failed"):
        assert time.monotonic() < deadline, f"the job did not end: {progress}"
        time.sleep(0.05)
    return progress


@pytest.mark.django_db(transaction=True)
def test_a_coverage_plan_runs_on_commit_reports_progress_and_makes_a_route(world):
    with transaction.atomic():
        job_id = jobs.start_coverage_plan(
            field=world.field,
            by=world.owner,
            request=CoverageRequest(working_width_m=6.0, min_turn_radius_m=3.0, name="Big one"),
        )
        assert jobs.coverage_progress(job_id)["state"] == "queued"
    progress = wait_for_end(job_id)
    assert progress["state"] == "done" and progress["progress"] == 1.0
    route = Route.objects.get(pk=progress["route_id"])
    assert route.name == "Big one" and route.field == world.field
    assert route.created_by == world.owner and len(route.points) > 2


def test_the_job_reports_progress_while_it_plans(world, monkeypatch):
    seen = []
    real = jobs._set_progress
    monkeypatch.setattr(
        jobs,
        "_set_progress",
        lambda job_id, **state: (seen.append(state["progress"]), real(job_id, **state)),
    )
    request = CoverageRequest(working_width_m=6.0, min_turn_radius_m=3.0)
    jobs.plan_coverage_job("job-1", world.field.id, request.__dict__, None)
    assert seen == sorted(seen) and 0 < seen[1] < 1 and seen[-1] == 1.0


def test_a_field_that_cannot_be_planned_is_a_failed_job_not_an_error(world):
    request = CoverageRequest(working_width_m=6.0, headland_m=500.0)
    jobs.plan_coverage_job("job-2", world.field.id, request.__dict__, None)
    progress = jobs.coverage_progress("job-2")
    assert progress["state"] == "failed" and "headland" in progress["error"]
    assert not Route.objects.filter(source_format="coverage").exists()


def test_an_unknown_job_has_no_progress():
    assert jobs.coverage_progress("nope") is None


def test_the_analysis_of_a_task_that_is_gone_is_nothing(world):
    assert jobs.render_session_analysis(12345) is None


def test_a_session_without_telemetry_stores_why_it_has_no_analysis(
    world, django_capture_on_commit_callbacks
):
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_leader",
        params={"leader_id": world.tractor.id, "mode": "right"},
    )
    services.current_directive(world.robot)
    with django_capture_on_commit_callbacks(execute=True):
        services.apply_task_status(
            world.robot,
            [
                {
                    "task_id": task.id,
                    "revision": task.revision,
                    "status": "failed",
                    "progress": 0.1,
                    "message": "leader lost",
                }
            ],
        )
    stored = orjson.loads(default_storage.open(jobs.analysis_path(task.id)).read())
    assert stored["task"] == task.id and stored["error"]


def test_a_finished_follow_leader_task_gets_its_analysis_stored(
    world, monkeypatch, django_capture_on_commit_callbacks
):
    analysis = types.ModuleType("tasks.analysis")
    analysis.analyse_session = lambda task: {"task": task.id, "rms_error_m": 0.12}
    monkeypatch.setitem(sys.modules, "tasks.analysis", analysis)
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_leader",
        params={"leader_id": world.tractor.id, "mode": "right"},
    )
    services.current_directive(world.robot)  # delivered with a report's answer
    with django_capture_on_commit_callbacks(execute=True):
        services.apply_task_status(
            world.robot,
            [
                {
                    "task_id": task.id,
                    "revision": task.revision,
                    "status": "succeeded",
                    "progress": 1.0,
                    "message": "leader parked",
                }
            ],
        )
    task.refresh_from_db()
    assert task.state == State.SUCCEEDED
    stored = orjson.loads(default_storage.open(jobs.analysis_path(task.id)).read())
    assert stored == {"task": task.id, "rms_error_m": 0.12}


@pytest.mark.django_db(transaction=True)
def test_the_api_starts_a_plan_and_the_page_polls_it(world):
    operator = world.client(world.operator)
    started = operator.post(
        f"/api/v1/fields/{world.field.id}/coverage/jobs",
        {"working_width_m": 6.0, "min_turn_radius_m": 3.0},
        format="json",
    )
    assert started.status_code == 202 and started.json()["state"] == "queued"
    wait_for_end(started.json()["job"])
    polled = operator.get(f"/api/v1/coverage/jobs/{started.json()['job']}").json()
    assert polled["state"] == "done" and polled["progress"] == 1.0
    assert Route.objects.get(pk=polled["route_id"]).field == world.field


def test_the_api_keeps_plans_to_the_farm_and_its_operators(world):
    job_id = jobs.start_coverage_plan(field=world.field, request=CoverageRequest(6.0))
    assert world.client(world.outsider).get(f"/api/v1/coverage/jobs/{job_id}").status_code == 404
    assert world.client(world.viewer).get(f"/api/v1/coverage/jobs/{job_id}").status_code == 200
    refused = world.client(world.viewer).post(
        f"/api/v1/fields/{world.field.id}/coverage/jobs", {"working_width_m": 6.0}, format="json"
    )
    assert refused.status_code == 403
    bad = world.client(world.owner).post(
        f"/api/v1/fields/{world.field.id}/coverage/jobs", {"working_width_m": -1}, format="json"
    )
    assert bad.status_code == 400


def test_a_follow_leader_session_ended_by_stop_is_analysed_too(
    world, monkeypatch, django_capture_on_commit_callbacks
):
    analysed = []
    analysis = types.ModuleType("tasks.analysis")
    analysis.analyse_session = lambda task: analysed.append(task.id) or {"task": task.id}
    monkeypatch.setitem(sys.modules, "tasks.analysis", analysis)
    task = services.dispatch(
        vehicle=world.robot,
        kind="follow_leader",
        params={"leader_id": world.tractor.id, "mode": "right"},
    )
    services.current_directive(world.robot)
    services.apply_task_status(
        world.robot,
        [
            {
                "task_id": task.id,
                "revision": task.revision,
                "status": "running",
                "progress": 0.0,
                "message": "",
            }
        ],
    )
    with django_capture_on_commit_callbacks(execute=True):
        services.stop(vehicle=world.robot)
    assert analysed == [task.id]
