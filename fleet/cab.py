"""The cab page on the manned tractor's tablet: each follower's slot error and the driver advice.

Top floor (it reads vehicles and tasks). The page polls `state.json` every
second: the followers' extras (slot error, saturated, slot speed) are in the
database, not in the live socket's messages. The advice itself is
agents.control.advice.driver_advice, the same pure function the scenario uses.
"""

from django.contrib.auth.decorators import login_required
from django.http import JsonResponse
from django.shortcuts import get_object_or_404, render
from django.utils import timezone
from django.utils.translation import gettext as _

from agents.control.advice import TROUBLE_SLOT_ERROR_M, FollowerReport, driver_advice
from fleet.permissions import farms_of
from fleet.units import number
from tasks.models import Task
from vehicles.commands import Command
from vehicles.models import Vehicle, iso_ms


def _vehicle(request, vehicle_id: int) -> Vehicle:
    return get_object_or_404(
        Vehicle.objects.select_related("farm").filter(farm__in=farms_of(request.user)),
        pk=vehicle_id,
    )


@login_required
def cab(request, vehicle_id: int):
    vehicle = _vehicle(request, vehicle_id)
    config = {
        "state_url": f"/cab/{vehicle.id}/state.json",
        "poll_ms": 1000,
        "hold_ms": 3000,
        "in_slot_m": TROUBLE_SLOT_ERROR_M,  # nearer than this a follower is in its slot
    }
    return render(
        request, "fleet/cab.html", {"vehicle": vehicle, "farm": vehicle.farm, "config": config}
    )


@login_required
def cab_state(request, vehicle_id: int):
    return JsonResponse(cab_snapshot(_vehicle(request, vehicle_id)))


def cab_snapshot(tractor: Vehicle) -> dict:
    """What the cab shows now: the followers of this tractor and, if needed, the advice."""
    tasks = (
        Task.objects.open()
        .filter(kind=Command.FOLLOW_LEADER, leader=tractor)
        .select_related("vehicle")
        .order_by("vehicle__name")
    )
    now = timezone.now()
    leader_speed = tractor.speed or 0.0
    followers = [_follower(task, now, leader_speed) for task in tasks]
    # A follower that is offline reports nothing new: its old extras must not steer the driver.
    reports = [f["report"] for f in followers if f["report"] is not None]
    advice = driver_advice(leader_speed, reports) if reports else None
    return {
        "tractor": {
            "id": tractor.id,
            "name": tractor.name,
            "online": tractor.is_online(now),
            "speed_kmh": round(leader_speed * 3.6, 1),
            # A Stop in force (Stop all covers the manned tractor too): the driver must see it.
            "stop": tractor.stop_note(),
        },
        "followers": [f["shown"] for f in followers],
        "advice": None
        if advice is None
        else {
            "message": advice.message,
            # The same advice in the driver's language: the words, then the speed.
            "words": _("Slow down to"),
            "target": _speed_kmh(advice.target_speed_kmh),
            "target_speed_kmh": advice.target_speed_kmh,
            "followers": advice.followers,
        },
        "server_time": iso_ms(now),
    }


def _speed_kmh(kmh: float) -> str:
    return f"{number(kmh, 0 if float(kmh).is_integer() else 1)} km/h"


def _follower(task: Task, now, leader_speed_mps: float) -> dict:
    robot = task.vehicle
    extras = robot.extras or {}
    error = extras.get("slot_error_m")
    online = robot.is_online(now)
    shown = {
        "id": robot.id,
        "name": robot.name,
        "task_id": task.id,
        "online": online,
        "mode": (task.params or {}).get("mode"),
        "lambda_m": (task.params or {}).get("lambda_m"),
        "slot_error_m": error,
        "saturated": bool(extras.get("saturated", False)),
        "waiting_for_leader": bool(extras.get("waiting_for_leader", False)),
        "state": robot.state,
    }
    report = None
    if online and isinstance(error, int | float):
        # An agent that predates slot_speed_mps: its slot moves with the tractor (ratio 1).
        slot_speed = extras.get("slot_speed_mps")
        report = FollowerReport(
            robot.name,
            float(error),
            bool(extras.get("saturated", False)),
            robot.max_speed_mps,
            float(slot_speed) if isinstance(slot_speed, int | float) else leader_speed_mps,
        )
    return {"shown": shown, "report": report}
