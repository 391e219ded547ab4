"""The agent protocol's words (docs/protocol.md), written once for both sides.

The agents speak them and the server (vehicles/agent/, vehicles/rules.py, tasks/)
checks and reads them, so a path, a state or the time format cannot drift apart.
Like the rest of agents/, this imports nothing of Django.
"""

from __future__ import annotations

from datetime import UTC, datetime

# The routes, under the server's address.
REPORT_PATH = "/api/agent/v1/report"
WAIT_PATH = "/api/agent/v1/wait"  # the doorbell
CAMERA_PATH = "/api/agent/v1/camera"

# A task's status, as the vehicle reports it (`task_status[].status`).
RUNNING, SUCCEEDED, FAILED = "running", "succeeded", "failed"
TASK_STATUSES = (RUNNING, SUCCEEDED, FAILED)
TERMINAL_STATUSES = (SUCCEEDED, FAILED)

# The vehicle's state, as each sample carries it (`samples[].state`).
IDLE = "idle"
ERROR = "error"
# a robot tractor's
GOING_TO_FIELD = "going_to_field"
FOLLOWING_LEADER = "following_leader"
FOLLOWING_WAYPOINTS = "following_waypoints"
GOING_TO_CHARGING_STATION = "going_to_charging_station"
CHARGING = "charging"
STOPPED = "stopped"
HOLDING = "holding"
# a manned tractor's
DRIVING = "driving"
# a charging station's
AT_WALL = "at_wall"
MOVING_TO_ROBOT = "moving_to_robot"
PLUGGING = "plugging"
PLUGGED = "plugged"
UNPLUGGING = "unplugging"
RETURNING_CABLE = "returning_cable"


def wire_time(moment: datetime) -> str:
    """ISO 8601 UTC with milliseconds and a Z: `2026-12-13T11:30:00.123Z`."""
    return moment.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def iso_utc(unix_s: float) -> str:
    """Unix seconds as a wire time."""
    return wire_time(datetime.fromtimestamp(unix_s, tz=UTC))


def parse_iso_utc(text: str) -> float:
    """ISO 8601 (with Z or an offset) -> unix seconds."""
    stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=UTC)
    return stamp.timestamp()
