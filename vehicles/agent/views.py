"""The agent protocol's endpoints (docs/protocol.md): report in, directive out; camera."""

import asyncio
import json
import logging

import orjson
from asgiref.sync import sync_to_async
from channels.db import database_sync_to_async
from django.conf import settings
from django.db import DatabaseError
from django.http import HttpRequest, HttpResponse
from django.utils import timezone
from django.views.decorators.csrf import csrf_exempt
from django.views.decorators.http import require_POST

from fleet.live import held_messages, send_held, send_to_farm
from vehicles.agent.doorbell import wait_for_command
from vehicles.agent.store import ingest_for_key, sample_rows, vehicle_for_key
from vehicles.agent.validate import Limits, Problem, Report, read_report
from vehicles.agent.writer import ReportWriter
from vehicles.jpeg import jpeg_problem
from vehicles.models import CameraFrame, Vehicle, iso_ms

logger = logging.getLogger(__name__)

_SQLITE = settings.DATABASES["default"]["ENGINE"].endswith("sqlite3")
# One writer thread per process. SQLite takes one writer at a time anyway. PostgreSQL
# takes concurrent writers, but they come from the server processes: a process's
# threads share one GIL with its event loop, and with four writers each statement's
# answer waited for it (bench/, 100 vehicles x 5 Hz: live p99 156-700 ms with four,
# 90-170 ms with one, the same reports taken, 8-20 % less CPU a report).
WRITER = ReportWriter(sqlite=_SQLITE)


async def _on_report_thread(work, *args, samples: int = 0):
    """work(*args) on a report writer (AGENT_DB_THREAD off: on a thread made for
    the request, as Django would, for bench/ to compare)."""
    if settings.AGENT_DB_THREAD:
        return await WRITER.run(work, *args, samples=samples)

    def run():
        with held_messages() as messages:
            return work(*args), messages

    result, messages = await sync_to_async(run)()
    await send_held(messages)
    return result


def _json(body: dict, status: int = 200) -> HttpResponse:
    return HttpResponse(orjson.dumps(body), status=status, content_type="application/json")


def bearer_secret(authorization: str) -> str | None:
    """The key of an `Authorization: Bearer KEY` header, or None."""
    scheme, _, secret = authorization.partition(" ")
    return secret.strip() if scheme.lower() == "bearer" and secret.strip() else None


def _bearer(request: HttpRequest) -> str | None:
    return bearer_secret(request.headers.get("Authorization", ""))


async def _vehicle(request: HttpRequest) -> Vehicle | None:
    secret = _bearer(request)
    return await sync_to_async(vehicle_for_key)(secret) if secret else None


JSON_ONLY = {"error": "the body must be JSON (Content-Type: application/json)"}


def is_json(content_type: str | None) -> bool:
    """The agent API takes JSON only: a form or text body is a 415, whatever it holds."""
    media_type = (content_type or "").partition(";")[0].strip().lower()
    return media_type == "application/json"


STORE_FAILED = {"error": "the report could not be stored just now; send it again"}
WAIT_FAILED = {"error": "the server cannot wait just now; ask again"}
UNAUTHORISED = {"error": "a valid vehicle key is required (Authorization: Bearer ...)"}


def _unauthorised() -> HttpResponse:
    response = _json(UNAUTHORISED, 401)
    response["WWW-Authenticate"] = "Bearer"
    return response


@csrf_exempt
@require_POST
async def report(request: HttpRequest) -> HttpResponse:
    status, answer = await answer_report(
        _bearer(request), request.body, request.headers.get("Content-Type")
    )
    return _unauthorised() if status == 401 else _json(answer, status)


async def answer_report(
    secret: str | None, raw: bytes, content_type: str | None = "application/json"
) -> tuple[int, dict]:
    """(status, JSON body) for a report: shared by the Django view and the lean
    ASGI route (vehicles/agent/route.py) so both check and answer alike.

    The body is read before the key is checked so that both the key lookup and
    the ingest take one trip to the database thread, not two (a trip costs
    about a millisecond under load, bench/). The answers keep their order:
    401 for a bad key whatever the body, then 415 for a body that is not JSON,
    then 400 for a bad one."""
    refusal, parsed = ((415, JSON_ONLY), None) if not is_json(content_type) else _read(raw)
    samples = len(parsed.samples) if parsed else 0
    try:
        rows = sample_rows(parsed) if parsed else []
        answer = (
            await _on_report_thread(ingest_for_key, secret, parsed, rows, samples=samples)
            if secret
            else None
        )
    except (DatabaseError, OSError):
        # Nothing of the report was stored; the agent keeps it and sends it again.
        logger.exception("a report could not be stored")
        return 503, STORE_FAILED
    if answer is None:
        return 401, UNAUTHORISED
    return refusal or (200, answer)


async def answer_wait(
    secret: str | None,
    raw: bytes,
    gone: asyncio.Future | None = None,
    content_type: str | None = "application/json",
) -> tuple[int, dict]:
    """(status, JSON body) for the doorbell (vehicles/agent/doorbell.py): the vehicle's
    command revision, as soon as it differs from the one the agent sent."""
    try:
        vehicle = (
            await database_sync_to_async(vehicle_for_key)(secret, touch=False) if secret else None
        )
        if vehicle is None:
            return 401, UNAUTHORISED
        if not is_json(content_type):
            return 415, JSON_ONLY
        known, problem = _known_revision(raw)
        if problem:
            return 400, {"error": "invalid wait", "problems": [problem]}
        revision = await wait_for_command(vehicle.id, known, gone)
    except Exception:  # noqa: BLE001 - the database or the channel layer is away
        logger.exception("a doorbell could not be answered")
        return 503, WAIT_FAILED
    if revision is None:  # the vehicle was deleted while it waited
        return 401, UNAUTHORISED
    return 200, {"revision": revision, "server_time": iso_ms(timezone.now())}


def _known_revision(raw: bytes) -> tuple[int | None, dict | None]:
    """The revision the agent last heard (None before its first answer), or the
    problem with the body, naming the field."""
    try:
        body = orjson.loads(raw)
    except orjson.JSONDecodeError as problem:
        return None, {"field": "body", "message": f"not JSON: {problem}"}
    if not isinstance(body, dict):
        return None, {"field": "body", "message": "must be a JSON object"}
    if "revision" not in body:
        return None, {"field": "revision", "message": "is required (null before the first)"}
    known = body["revision"]
    if known is None or (isinstance(known, int) and not isinstance(known, bool) and known >= 0):
        return known, None
    return None, {
        "field": "revision",
        "message": f"must be a whole number of 0 or more, or null; got {known!r}",
    }


def _read(raw: bytes) -> tuple[tuple[int, dict] | None, Report | None]:
    """The checked report, or the 400 that names what is wrong with it."""
    limits = Limits(
        settings.MAX_SAMPLES_PER_REPORT, settings.MAX_SAMPLE_AGE_DAYS, settings.MAX_SAMPLE_FUTURE_S
    )
    try:
        parsed = read_report(orjson.loads(raw), limits, timezone.now())
    except orjson.JSONDecodeError as refused:
        parsed = _read_refused(raw, refused, limits)
    if parsed.problems:
        return _invalid([p.as_dict() for p in parsed.problems]), None
    return None, parsed


def _read_refused(raw: bytes, refused: ValueError, limits: Limits) -> Report:
    """A body orjson refused: Python's json reads NaN and Infinity, so the 400 can say
    which sample and field carried one instead of "not JSON". Only the problems are
    taken from that reading; a body orjson refuses is never stored."""
    not_json = Problem(None, "body", f"not JSON: {refused}")
    try:
        body = json.loads(raw)
    except (ValueError, RecursionError):  # RecursionError: nested deeper than ~1,000
        return Report("", [], [], None, problems=[not_json])
    parsed = read_report(body, limits, timezone.now(), lenient_json=True)
    parsed.problems = parsed.problems or [not_json]
    return parsed


def _invalid(problems: list[dict]) -> tuple[int, dict]:
    return 400, {"error": "invalid report", "problems": problems}


@csrf_exempt
@require_POST
async def camera(request: HttpRequest) -> HttpResponse:
    vehicle = await _vehicle(request)
    if vehicle is None:
        return _unauthorised()
    media_type = (request.content_type or "").strip().lower()
    if media_type != "image/jpeg":
        return _json({"error": "the body must be a JPEG image (Content-Type: image/jpeg)"}, 415)
    body = request.body
    if len(body) > settings.CAMERA_MAX_BYTES:
        return _json({"error": f"frame larger than {settings.CAMERA_MAX_BYTES} bytes"}, 413)
    # Decoding takes a few milliseconds: off the thread that serves the database.
    problem = await sync_to_async(jpeg_problem, thread_sensitive=False)(body)
    if problem:
        return _json({"error": problem}, 400)
    await sync_to_async(_keep_frame)(vehicle, body)
    return HttpResponse(status=204)


def _keep_frame(vehicle: Vehicle, jpeg: bytes) -> None:
    now = timezone.now()
    CameraFrame.objects.update_or_create(vehicle=vehicle, defaults={"jpeg": jpeg, "taken_at": now})
    send_to_farm(vehicle.farm_id, "camera", {"vehicle": vehicle.id, "taken_at": now.isoformat()})
