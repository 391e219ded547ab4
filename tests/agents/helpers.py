"""Shared pieces for behaviour tests: a status recorder, answers, and a stepping loop."""

from __future__ import annotations

import time
from typing import Any

from agents.protocol import iso_utc


class StatusRecorder:
    def __init__(self) -> None:
        self.entries: list[dict[str, Any]] = []

    def report_task_status(
        self, task_id: int, revision: int, status: str, progress: float, message: str = ""
    ) -> None:
        self.entries.append(
            {
                "task_id": task_id,
                "revision": revision,
                "status": status,
                "progress": progress,
                "message": message,
            }
        )

    def last(self, task_id: int) -> dict[str, Any]:
        return [e for e in self.entries if e["task_id"] == task_id][-1]

    def statuses(self, task_id: int) -> list[str]:
        return [e["status"] for e in self.entries if e["task_id"] == task_id]


def answer(directive: dict | None = None, stop: bool = False, **config: Any) -> dict:
    return {
        "acked_seq": 0,
        "directive": directive,
        "stop": stop,
        "server_time": iso_utc(time.time()),
        "config": {
            "report_interval_idle_s": 1.0,
            "report_interval_moving_s": 0.2,
            "lease_s": 10.0,
            "battery_low_pct": 25.0,
            "battery_target_pct": 90.0,
            "max_speed_mps": 1.8,
            "farm_boundary": None,
            **config,
        },
    }


def directive(
    task_id: int, kind: str, params: dict, revision: int = 1, expires_in_s: float = 600.0
) -> dict:
    return {
        "task_id": task_id,
        "revision": revision,
        "kind": kind,
        "params": params,
        "expires_at": iso_utc(time.time() + expires_in_s),
    }


def send_pose(leader: Any, to: Any, lat: float, lon: float, heading: float, speed: float) -> None:
    """One pose of a tractor going straight (yaw rate 0) outside a field, as its agent
    streams it over m2m."""
    leader.send(
        to, "pose", lat=lat, lon=lon, heading=heading, speed=speed, yaw_rate=0.0, in_field=False
    )
