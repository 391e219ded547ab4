"""Reading an agent's report: every problem named by sample and field.

Hand-written rather than a DRF serializer because this is the hottest path of
the server (every vehicle, 5-10 times a second) and a serializer per sample
costs more than the insert itself; the rules are the protocol's (docs/protocol.md).

Whatever a report holds, each problem is a Problem here (a 400), never an error
the database finds later (a 5xx that would tell the agent to send it again):
numbers fit their columns, times are moments a datetime can hold, text holds no
NUL (PostgreSQL cannot store one), and a sample's extras are bounded in size and
depth. The checks are bounded too: the extras are measured as the JSON they are
stored as (orjson, in C), and only nested extras are walked, within the size limit.
"""

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta

import orjson

from agents.protocol import TASK_STATUSES

BOOT_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
HOST = re.compile(r"^[A-Za-z0-9._:%-]{1,100}$")  # a name or an IPv4/IPv6 address
BIGINT = 2**63  # seq, task ids and revisions are 64-bit columns
TIME_MAX_CHARS = 40  # "2026-12-13T11:30:00.123456+01:00" is 32
EXTRAS_MAX_BYTES = 4096  # a sample's extras as compact JSON; the agents send ~300
EXTRAS_MAX_DEPTH = 8  # the extras object itself is depth 1; the agents send 1-2
MESSAGE_MAX_CHARS = 500
MAX_SET_ASIDE = 50  # notices of set-aside samples in one report
NUMBER_RANGES = {
    "lat": (-90.0, 90.0),
    "lon": (-180.0, 180.0),
    "heading": (0.0, 360.0),
    "speed": (-50.0, 50.0),
    "battery": (0.0, 100.0),
}
_RANGES = tuple(NUMBER_RANGES.items())


@dataclass
class Problem:
    sample: int | None
    field: str
    message: str

    def as_dict(self) -> dict:
        return {"sample": self.sample, "field": self.field, "message": self.message}


@dataclass
class Report:
    boot_id: str
    samples: list[dict]
    task_status: list[dict]
    m2m: dict | None
    problems: list[Problem] = field(default_factory=list)
    set_aside: list[dict] = field(default_factory=list)


class Limits:
    def __init__(self, max_samples: int, max_age_days: float, max_future_s: float) -> None:
        self.max_samples = max_samples
        self.max_age = timedelta(days=max_age_days)
        self.max_future = timedelta(seconds=max_future_s)


def read_report(body, limits: Limits, now: datetime, lenient_json: bool = False) -> Report:
    """The report with its values checked and times parsed, and a list of what is wrong.

    `lenient_json`: the body was read by Python's json, which takes NaN and Infinity
    (orjson refuses them), so the extras are searched for them to name the sample."""
    if not isinstance(body, dict):
        report = Report("", [], [], None)
        report.problems.append(Problem(None, "body", "must be a JSON object"))
        return report
    report = Report(_boot_id(body.get("boot_id")), [], [], None)
    if not report.boot_id:
        report.problems.append(Problem(None, "boot_id", "must be 8-64 letters, digits, _ or -"))
    checks = _SampleChecks(limits, now, report.problems, lenient_json)
    report.samples = _samples(body.get("samples", []), checks)
    report.task_status = _task_statuses(body.get("task_status", []), report.problems)
    report.m2m = _m2m(body.get("m2m"), report.problems)
    report.set_aside = _set_aside(body.get("set_aside", []), report.problems)
    return report


def _boot_id(value) -> str:
    return value if isinstance(value, str) and BOOT_ID.match(value) else ""


@dataclass
class _SampleChecks:
    limits: Limits
    now: datetime
    problems: list[Problem]
    lenient_json: bool


def _samples(raw, checks: _SampleChecks) -> list[dict]:
    problems, limits = checks.problems, checks.limits
    if not isinstance(raw, list):
        problems.append(Problem(None, "samples", "must be a list"))
        return []
    if len(raw) > limits.max_samples:
        problems.append(Problem(None, "samples", f"at most {limits.max_samples} per report"))
        return []
    samples = []
    seen: set[int] = set()
    for index, item in enumerate(raw):
        sample = _sample(index, item, checks)
        if sample is None:
            continue
        if sample["seq"] in seen:
            problems.append(Problem(index, "seq", f"seq {sample['seq']} appears twice"))
        seen.add(sample["seq"])
        samples.append(sample)
    return samples


def _sample(index: int, item, checks: _SampleChecks):
    problems = checks.problems
    if not isinstance(item, dict):
        problems.append(Problem(index, "sample", "must be a JSON object"))
        return None
    before = len(problems)
    seq = item.get("seq")
    if not _whole(seq):
        problems.append(Problem(index, "seq", f"required: a whole number from 0 to {BIGINT - 1}"))
    t = _time(index, item.get("t"), checks)
    values = {}
    for name, (low, high) in _RANGES:
        value = item.get(name)
        # Most values of every sample are floats in range (NaN and infinities are not).
        in_range = type(value) is float and low <= value <= high
        values[name] = value if in_range else _number(index, name, value, problems)
    if (item.get("lat") is None) != (item.get("lon") is None):
        problems.append(Problem(index, "lat", "lat and lon come together or not at all"))
    state = item.get("state", "")
    if not isinstance(state, str) or len(state) > 32 or "\x00" in state:
        problems.append(Problem(index, "state", "must be text of at most 32 characters, no NUL"))
    extras = item.get("extras")
    extras_json = None if extras is None else _extras(index, extras, checks)
    if len(problems) > before:
        return None
    if values["heading"] == 360.0:
        values["heading"] = 0.0
    return {
        "seq": seq,
        "t": t,
        "state": state,
        "extras": extras,
        "extras_json": extras_json,
        **values,
    }


def _whole(value) -> bool:
    """A whole number a 64-bit column holds, of 0 or more (a bool is not one)."""
    return type(value) is int and 0 <= value < BIGINT


def _time(index: int, value, checks: _SampleChecks):
    problems = checks.problems
    if not isinstance(value, str) or len(value) > TIME_MAX_CHARS:
        problems.append(Problem(index, "t", "required: an ISO 8601 UTC time"))
        return None
    try:
        moment = datetime.fromisoformat(value)
        if moment.tzinfo is None:
            problems.append(Problem(index, "t", "must carry a time zone (Z for UTC)"))
            return None
        moment = moment.astimezone(UTC)
    except (ValueError, OverflowError):  # no such day; or a year 1 / 9999 a zone pushes out
        problems.append(Problem(index, "t", f"{value!r} is not an ISO 8601 time"))
        return None
    limits, now = checks.limits, checks.now
    if moment > now + limits.max_future or moment < now - limits.max_age:
        problems.append(Problem(index, "t", f"{value} is too far from the server's time"))
        return None
    return moment


def _extras(index: int, extras, checks: _SampleChecks) -> str | None:
    """The extras as the JSON text that is stored, or None after naming what is wrong."""
    problems = checks.problems
    if not isinstance(extras, dict):
        problems.append(Problem(index, "extras", "must be a JSON object"))
        return None
    if checks.lenient_json:
        where = _not_finite(extras, "extras")
        if where:
            problems.append(Problem(index, where, "must be a finite number (NaN is not JSON)"))
            return None
    try:
        text = orjson.dumps(extras)
    except orjson.JSONEncodeError:  # nested hundreds deep, or a number beyond 64 bits
        problems.append(
            Problem(index, "extras", f"must nest at most {EXTRAS_MAX_DEPTH} deep, numbers 64-bit")
        )
        return None
    if len(text) > EXTRAS_MAX_BYTES:
        problems.append(Problem(index, "extras", f"must be at most {EXTRAS_MAX_BYTES} bytes"))
        return None
    if b"\\u0000" in text:
        problems.append(Problem(index, "extras", "must not contain a NUL character"))
        return None
    if not _nests_within(extras, EXTRAS_MAX_DEPTH - 1):
        problems.append(Problem(index, "extras", f"must nest at most {EXTRAS_MAX_DEPTH} deep"))
        return None
    return text.decode()


def _nests_within(value: dict | list, depth: int) -> bool:
    """No object or list deeper than `depth` below this one (the agents' are flat:
    the loop over the values is all that runs)."""
    for child in value.values() if isinstance(value, dict) else value:
        if isinstance(child, dict | list) and (depth <= 0 or not _nests_within(child, depth - 1)):
            return False
    return True


def _not_finite(value, where: str) -> str | None:
    """Where in `value` a NaN or an infinity is, as "extras.key"; only for a body that
    Python's json read, which orjson had refused (never on the hot path)."""
    if isinstance(value, float):
        return None if math.isfinite(value) else where
    children: Iterable[tuple[str, object]]
    if isinstance(value, dict):
        children = value.items()
    elif isinstance(value, list):
        children = ((f"[{n}]", child) for n, child in enumerate(value))
    else:
        return None
    for key, child in children:
        found = _not_finite(child, f"{where}{key}" if key[0] == "[" else f"{where}.{key}")
        if found:
            return found
    return None


def _number(index: int, name: str, value, problems: list[Problem]) -> float | None:
    low, high = NUMBER_RANGES[name]
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        problems.append(Problem(index, name, "must be a number or null"))
        return None
    if not math.isfinite(value):
        problems.append(Problem(index, name, "must be a finite number"))
        return None
    if not low <= value <= high:
        problems.append(Problem(index, name, f"must be between {low:g} and {high:g}"))
        return None
    return float(value)


def _task_statuses(raw, problems: list[Problem]) -> list[dict]:
    if not isinstance(raw, list):
        problems.append(Problem(None, "task_status", "must be a list"))
        return []
    statuses = []
    for index, item in enumerate(raw):
        where = f"task_status[{index}]"
        if not isinstance(item, dict):
            problems.append(Problem(None, where, "must be a JSON object"))
            continue
        task_id, revision, status = item.get("task_id"), item.get("revision"), item.get("status")
        progress, message = item.get("progress", 0.0), item.get("message", "")
        if not _whole(task_id) or not _whole(revision):
            problems.append(
                Problem(None, where, f"task_id and revision must be whole numbers below {BIGINT}")
            )
        elif status not in TASK_STATUSES:
            problems.append(Problem(None, where, f"status must be one of {sorted(TASK_STATUSES)}"))
        elif type(progress) not in (int, float) or not 0.0 <= progress <= 1.0:
            problems.append(Problem(None, where, "progress must be between 0 and 1"))
        elif not _text(message):
            problems.append(Problem(None, where, "message must be text without NUL"))
        else:
            message = message[:MESSAGE_MAX_CHARS]
            statuses.append(
                {
                    "task_id": task_id,
                    "revision": revision,
                    "status": status,
                    "progress": float(progress),
                    "message": message,
                }
            )
    return statuses


def _text(value) -> bool:
    return isinstance(value, str) and "\x00" not in value


def _m2m(raw, problems: list[Problem]) -> dict | None:
    if raw is None:
        return None
    port = raw.get("port") if isinstance(raw, dict) else None
    host = raw.get("host") if isinstance(raw, dict) else None
    if (
        not isinstance(host, str)
        or not HOST.match(host)
        or type(port) is not int
        or not 0 < port < 65536
    ):
        problems.append(
            Problem(None, "m2m", "must be {host: a host name or address, port: 1-65535}")
        )
        return None
    return {"host": host, "port": port}


def _set_aside(raw, problems: list[Problem]) -> list[dict]:
    """The agent's notices of samples it set aside (docs/protocol.md): recorded as an event."""
    if raw == []:
        return []
    if not isinstance(raw, list) or len(raw) > MAX_SET_ASIDE or not all(map(_notice, raw)):
        problems.append(
            Problem(
                None,
                "set_aside",
                f"must be a list of at most {MAX_SET_ASIDE} {{boot_id, seq, reason}}",
            )
        )
        return []
    return [
        {"boot_id": n["boot_id"], "seq": n.get("seq"), "reason": n["reason"][:MESSAGE_MAX_CHARS]}
        for n in raw
    ]


def _notice(notice) -> bool:
    return (
        isinstance(notice, dict)
        and isinstance(notice.get("boot_id"), str)
        and BOOT_ID.match(notice["boot_id"]) is not None
        and (notice.get("seq") is None or _whole(notice["seq"]))
        and _text(notice.get("reason"))
    )
