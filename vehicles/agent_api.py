"""The agent protocol's endpoints (docs/protocol.md): report in, directive out; camera."""

import json
from concurrent.futures import ThreadPoolExecutor

import orjson
from asgiref.sync import sync_to_async
from django.conf import settings
from django.db import DatabaseError, connection
from django.http import HttpRequest, HttpResponse
from django.utils import timezone
from django.views.decorators.csrf import csrf_exempt
from django.views.decorators.http import require_POST

from fleet.live import send_to_farm
from vehicles.ingest import ingest, vehicle_for_key
from vehicles.models import CameraFrame, Vehicle
from vehicles.report import Limits, Report, read_report

JPEG_MAGIC = b"\xff\xd8\xff"

# Agent reports do their database work on threads of their own that the server
# process keeps. Under ASGI each request would otherwise run it in a new thread
# with a new connection: with SQLite 64 agents then hold 64 write attempts that
# queue in SQLite's busy handler, whose sleeps grow to 100 ms (bench/: p99 7.1 s
# -> 1.1 s, 90 -> 100 reports/s). SQLite gets one thread that keeps its
# connection: one report at a time per process (the two processes still write side
# by side). PostgreSQL takes concurrent writers: a few threads, each giving its
# connection back to the process's pool after every report, so a broken one is
# never kept. The test client calls the view from the test's own thread and
# transaction, so tests keep that thread (AGENT_DB_THREAD is off there).
_SQLITE = settings.DATABASES["default"]["ENGINE"].endswith("sqlite3")
_REPORTS = ThreadPoolExecutor(max_workers=1 if _SQLITE else 4, thread_name_prefix="agent-reports")


async def _on_report_thread(work, *args):
    if not settings.AGENT_DB_THREAD:
        return await sync_to_async(work)(*args)

    def run():
        try:
            return work(*args)
        except DatabaseError:
            connection.close()  # never reuse a connection that failed; the next opens anew
            raise
        finally:
            if not _SQLITE:
                connection.close()  # back to the pool

    return await sync_to_async(run, thread_sensitive=False, executor=_REPORTS)()


def _json(body: dict, status: int = 200) -> HttpResponse:
    return HttpResponse(orjson.dumps(body), status=status, content_type="application/json")


def _bearer(request: HttpRequest) -> str | None:
    header = request.headers.get("Authorization", "")
    scheme, _, secret = header.partition(" ")
    return secret.strip() if scheme.lower() == "bearer" and secret.strip() else None


async def _vehicle(request: HttpRequest) -> Vehicle | None:
    secret = _bearer(request)
    return await _on_report_thread(vehicle_for_key, secret) if secret else None


def _parse(raw: bytes):
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError:
        # Python's json writes NaN and Infinity; read them so the 400 can say
        # which sample and field carried one instead of "not JSON".
        return json.loads(raw)


UNAUTHORISED = {"error": "a valid vehicle key is required (Authorization: Bearer ...)"}


def _unauthorised() -> HttpResponse:
    response = _json(UNAUTHORISED, 401)
    response["WWW-Authenticate"] = "Bearer"
    return response


@csrf_exempt
@require_POST
async def report(request: HttpRequest) -> HttpResponse:
    status, answer = await answer_report(_bearer(request), request.body)
    return _unauthorised() if status == 401 else _json(answer, status)


async def answer_report(secret: str | None, raw: bytes) -> tuple[int, dict]:
    """(status, JSON body) for a report: shared by the Django view and the lean
    ASGI route (vehicles/agent_asgi.py) so both check and answer alike.

    The body is read before the key is checked so that both the key lookup and
    the ingest take one trip to the database thread, not two (a trip costs
    about a millisecond under load, bench/). The answers keep their order:
    401 for a bad key whatever the body, then 400 for a bad body."""
    refusal, parsed = _read(raw)
    answer = await _on_report_thread(_ingest_for_key, secret, parsed)
    if answer is None:
        return 401, UNAUTHORISED
    return refusal or (200, answer)


def _read(raw: bytes) -> tuple[tuple[int, dict] | None, Report | None]:
    """The checked report, or the 400 that names what is wrong with it."""
    try:
        body = _parse(raw)
    except ValueError as problem:
        return (400, {"error": "invalid report", "problems": [
            {"sample": None, "field": "body", "message": f"not JSON: {problem}"}]}), None
    limits = Limits(settings.MAX_SAMPLES_PER_REPORT, settings.MAX_SAMPLE_AGE_DAYS,
                    settings.MAX_SAMPLE_FUTURE_S)
    parsed = read_report(body, limits, timezone.now())
    if parsed.problems:
        return (400, {"error": "invalid report",
                      "problems": [p.as_dict() for p in parsed.problems]}), None
    return None, parsed


def _ingest_for_key(secret: str | None, report: Report | None) -> dict | None:
    """None for an unknown key; the answer when there is a report to store; else {}."""
    vehicle = vehicle_for_key(secret) if secret else None
    if vehicle is None:
        return None
    return ingest(vehicle.id, report) if report is not None else {}


@csrf_exempt
@require_POST
async def camera(request: HttpRequest) -> HttpResponse:
    vehicle = await _vehicle(request)
    if vehicle is None:
        return _unauthorised()
    body = request.body
    if len(body) > settings.CAMERA_MAX_BYTES:
        return _json({"error": f"frame larger than {settings.CAMERA_MAX_BYTES} bytes"}, 413)
    if not body.startswith(JPEG_MAGIC):
        return _json({"error": "the body must be a JPEG image"}, 400)
    await sync_to_async(_keep_frame)(vehicle, body)
    return HttpResponse(status=204)


def _keep_frame(vehicle: Vehicle, jpeg: bytes) -> None:
    now = timezone.now()
    CameraFrame.objects.update_or_create(vehicle=vehicle, defaults={"jpeg": jpeg, "taken_at": now})
    send_to_farm(vehicle.farm_id, "camera", {"vehicle": vehicle.id, "taken_at": now.isoformat()})
