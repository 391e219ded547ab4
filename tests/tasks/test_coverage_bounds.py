"""Coverage planning has bounds: a field too large, one that needs too many swaths, or
one outside the farm's fence or far from a farm without one, is refused at once with
the limit named; a large plan runs as a job, outside the request, within a time limit."""

import math
import threading
import time

import pytest

from fleet.models import Field
from tasks import imports, jobs
from tasks.imports import CoverageRequest
from tests.conftest import FARM_A_LAT, FARM_A_LON, square

M_PER_DEG_LAT = 111_320.0


def square_m(lat: float, lon: float, side_m: float) -> dict:
    """A square field of `side_m` metres a side (roughly), as GeoJSON."""
    half_lat = side_m / M_PER_DEG_LAT / 2
    half_lon = side_m / (M_PER_DEG_LAT * math.cos(math.radians(lat))) / 2
    ring = [
        [lon - half_lon, lat - half_lat],
        [lon + half_lon, lat - half_lat],
        [lon + half_lon, lat + half_lat],
        [lon - half_lon, lat + half_lat],
    ]
    return {"type": "Polygon", "coordinates": [ring + [ring[0]]]}


def field(farm, name: str, boundary: dict, headland_m: float = 6.0) -> Field:
    made = Field(farm=farm, name=name, boundary=boundary, headland_m=headland_m)
    made.clean()
    made.save()
    return made


def plan(world, field_id: int, *, job: bool = False, user=None, **body):
    path = f"/api/v1/fields/{field_id}/coverage" + ("/jobs" if job else "")
    return world.client(user or world.owner).post(path, body, format="json")


@pytest.fixture
def large_fence(world):
    """Farm A's fence made large enough for large fields (its test fence is 2 km)."""
    world.farm_a.boundary = square(FARM_A_LAT, FARM_A_LON, 0.5)
    world.farm_a.save()
    return world


@pytest.mark.parametrize("job", [False, True], ids=["request", "job"])
def test_a_field_larger_than_the_area_cap_is_refused_at_once_naming_the_limit(large_fence, job):
    huge = field(large_fence.farm_a, "Huge", square_m(FARM_A_LAT, FARM_A_LON, 4_000))  # 1,600 ha
    started = time.monotonic()
    answer = plan(large_fence, huge.id, job=job, working_width_m=12)
    print(f"\n1,600 ha field refused in {time.monotonic() - started:.2f} s")
    assert answer.status_code == 400
    body = answer.json()
    assert "1,000 ha" in body["error"] and body.get("where", body.get("field")) == "field"


@pytest.mark.parametrize("job, cap", [(False, "300"), (True, "1,000")], ids=["request", "job"])
def test_too_many_swaths_are_refused_at_once_naming_the_limit(large_fence, job, cap):
    two_km = field(large_fence.farm_a, "Two km", square_m(FARM_A_LAT, FARM_A_LON, 2_000))
    started = time.monotonic()
    answer = plan(large_fence, two_km.id, job=job, working_width_m=0.5)
    print(f"\n2 km square at 0.5 m refused in {time.monotonic() - started:.2f} s")
    assert answer.status_code == 400
    body = answer.json()
    assert f"at most {cap}" in body["error"] and "4,007 swaths" in body["error"]
    assert body.get("where", body.get("field")) == "working_width_m"


def test_a_field_outside_the_farms_fence_is_refused(world):
    far = field(world.farm_a, "Far away", square_m(FARM_A_LAT + 0.9, FARM_A_LON, 300))
    answer = plan(world, far.id, working_width_m=12)
    assert answer.status_code == 400 and "fence" in answer.json()["error"]


def test_a_field_far_from_a_farm_without_a_fence_is_refused(world):
    assert world.farm_b.boundary is None
    far = field(world.farm_b, "Far away", square_m(world.farm_b.lat + 0.9, world.farm_b.lon, 300))
    answer = plan(world, far.id, user=world.outsider, working_width_m=12)
    assert answer.status_code == 400
    assert "km from the farm" in answer.json()["error"] and "20 km" in answer.json()["error"]


def test_a_near_field_of_a_farm_without_a_fence_is_planned(world):
    near = field(world.farm_b, "Near", square_m(world.farm_b.lat + 0.002, world.farm_b.lon, 200))
    answer = plan(world, near.id, user=world.outsider, working_width_m=12, preview=True)
    assert answer.status_code == 200


def test_a_plan_too_large_for_a_request_is_sent_to_a_job(large_fence):
    wide = field(large_fence.farm_a, "Wide", square_m(FARM_A_LAT, FARM_A_LON, 700))
    answer = plan(large_fence, wide.id, working_width_m=2, preview=True)  # ~345 swaths
    assert answer.status_code == 400
    assert "coverage/jobs" in answer.json()["error"]


def wait_for_job(client, job_id: str, timeout_s: float = 120) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        progress = client.get(f"/api/v1/coverage/jobs/{job_id}").json()
        if progress["state"] in ("done", "failed"):
            return progress
        time.sleep(0.05)
    raise AssertionError(f"the job did not end in {timeout_s} s: {progress}")


@pytest.mark.django_db(transaction=True)
def test_without_a_broker_the_job_runs_beside_the_request_not_inside_it(world, monkeypatch):
    threads = []
    real = imports.plan_field_coverage

    def spy(**kwargs):
        threads.append(threading.current_thread())
        return real(**kwargs)

    monkeypatch.setattr(imports, "plan_field_coverage", spy)
    operator = world.client(world.operator)
    started = plan(world, world.field.id, job=True, user=world.operator, working_width_m=6)
    assert started.status_code == 202 and started.json()["state"] == "queued"
    done = wait_for_job(operator, started.json()["job"])
    assert done["state"] == "done" and done["route_id"]
    assert threads and threads[0] is not threading.current_thread()


@pytest.mark.django_db(transaction=True)
def test_a_job_past_its_time_limit_fails_saying_so(world, settings):
    settings.COVERAGE_JOB_TIME_LIMIT_S = 0.0
    started = plan(world, world.field.id, job=True, working_width_m=6)
    assert started.status_code == 202
    failed = wait_for_job(world.client(world.owner), started.json()["job"])
    assert failed["state"] == "failed" and "time limit" in failed["error"]


def test_a_request_past_its_time_limit_is_a_400_pointing_to_a_job(world, settings):
    settings.COVERAGE_REQUEST_TIME_LIMIT_S = 0.0
    answer = plan(world, world.field.id, working_width_m=6, preview=True)
    assert answer.status_code == 400 and "time limit" in answer.json()["error"]


def test_a_job_within_every_limit_is_planned_in_full(world):
    request = CoverageRequest(working_width_m=6.0, min_turn_radius_m=3.0)
    jobs.plan_coverage_job("job-in-bounds", world.field.id, request.__dict__, None)
    assert jobs.coverage_progress("job-in-bounds")["state"] == "done"
