"""Reading an agent's report: every problem named by sample and field.

Hand-written rather than a DRF serializer because this is the hottest path of
the server (every vehicle, 5-10 times a second) and a serializer per sample
costs more than the insert itself; the rules are the protocol's (docs/protocol.md).
"""

import math
import re
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta

BOOT_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
TASK_STATUSES = {"running", "succeeded", "failed"}
NUMBER_RANGES = {
    "lat": (-90.0, 90.0),
    "lon": (-180.0, 180.0),
    "heading": (0.0, 360.0),
    "speed": (-50.0, 50.0),
    "battery": (0.0, 100.0),
}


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


class Limits:
    def __init__(self, max_samples: int, max_age_days: float, max_future_s: float) -> None:
        self.max_samples = max_samples
        self.max_age = timedelta(days=max_age_days)
        self.max_future = timedelta(seconds=max_future_s)


def read_report(body, limits: Limits, now: datetime) -> Report:
    """The report with its values checked and times parsed, and a list of what is wrong."""
    if not isinstance(body, dict):
        report = Report("", [], [], None)
        report.problems.append(Problem(None, "body", "must be a JSON object"))
        return report
    report = Report(_boot_id(body.get("boot_id")), [], [], None)
    if not report.boot_id:
        report.problems.append(Problem(None, "boot_id", "must be 8-64 letters, digits, _ or -"))
    report.samples = _samples(body.get("samples", []), limits, now, report.problems)
    report.task_status = _task_statuses(body.get("task_status", []), report.problems)
    report.m2m = _m2m(body.get("m2m"), report.problems)
    return report


def _boot_id(value) -> str:
    return value if isinstance(value, str) and BOOT_ID.match(value) else ""


def _samples(raw, limits: Limits, now: datetime, problems: list[Problem]) -> list[dict]:
    if not isinstance(raw, list):
        problems.append(Problem(None, "samples", "must be a list"))
        return []
    if len(raw) > limits.max_samples:
        problems.append(Problem(None, "samples", f"at most {limits.max_samples} per report"))
        return []
    samples = []
    seen: set[int] = set()
    for index, item in enumerate(raw):
        sample = _sample(index, item, limits, now, problems)
        if sample is None:
            continue
        if sample["seq"] in seen:
            problems.append(Problem(index, "seq", f"seq {sample['seq']} appears twice"))
        seen.add(sample["seq"])
        samples.append(sample)
    return samples


def _sample(index: int, item, limits: Limits, now: datetime, problems: list[Problem]):
    if not isinstance(item, dict):
        problems.append(Problem(index, "sample", "must be a JSON object"))
        return None
    before = len(problems)
    seq = item.get("seq")
    if not isinstance(seq, int) or isinstance(seq, bool) or seq < 0:
        problems.append(Problem(index, "seq", "required: a whole number >= 0"))
    t = _time(index, item.get("t"), limits, now, problems)
    values = {name: _number(index, name, item.get(name), problems) for name in NUMBER_RANGES}
    if (item.get("lat") is None) != (item.get("lon") is None):
        problems.append(Problem(index, "lat", "lat and lon come together or not at all"))
    state = item.get("state", "")
    if not isinstance(state, str) or len(state) > 32:
        problems.append(Problem(index, "state", "must be text of at most 32 characters"))
    extras = item.get("extras")
    if extras is not None and not isinstance(extras, dict):
        problems.append(Problem(index, "extras", "must be a JSON object"))
    if len(problems) > before:
        return None
    if values["heading"] == 360.0:
        values["heading"] = 0.0
    return {"seq": seq, "t": t, "state": state, "extras": extras, **values}


def _time(index: int, value, limits: Limits, now: datetime, problems: list[Problem]):
    if not isinstance(value, str):
        problems.append(Problem(index, "t", "required: an ISO 8601 UTC time"))
        return None
    try:
        moment = datetime.fromisoformat(value)
    except ValueError:
        problems.append(Problem(index, "t", f"{value!r} is not an ISO 8601 time"))
        return None
    if moment.tzinfo is None:
        problems.append(Problem(index, "t", "must carry a time zone (Z for UTC)"))
        return None
    moment = moment.astimezone(UTC)
    if moment > now + limits.max_future or moment < now - limits.max_age:
        problems.append(Problem(index, "t", f"{value} is too far from the server's time"))
        return None
    return moment


def _number(index: int, name: str, value, problems: list[Problem]) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        problems.append(Problem(index, name, "must be a number or null"))
        return None
    if not math.isfinite(value):
        problems.append(Problem(index, name, "must be a finite number"))
        return None
    low, high = NUMBER_RANGES[name]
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
        progress = item.get("progress", 0.0)
        if not isinstance(task_id, int) or not isinstance(revision, int):
            problems.append(Problem(None, where, "task_id and revision must be whole numbers"))
        elif status not in TASK_STATUSES:
            problems.append(Problem(None, where, f"status must be one of {sorted(TASK_STATUSES)}"))
        elif not isinstance(progress, int | float) or not 0.0 <= progress <= 1.0:
            problems.append(Problem(None, where, "progress must be between 0 and 1"))
        else:
            message = str(item.get("message", ""))[:500]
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


def _m2m(raw, problems: list[Problem]) -> dict | None:
    if raw is None:
        return None
    port = raw.get("port") if isinstance(raw, dict) else None
    host = raw.get("host") if isinstance(raw, dict) else None
    if (
        not isinstance(host, str)
        or not host
        or len(host) > 100
        or not isinstance(port, int)
        or not 0 < port < 65536
    ):
        problems.append(Problem(None, "m2m", "must be {host: text, port: 1-65535}"))
        return None
    return {"host": host, "port": port}
