"""The liveness sweep: a vehicle silent for OFFLINE_AFTER seconds becomes offline,
and a command that waited for an offline vehicle past its time gives up.

Runs periodically (Celery beat in production, `manage.py run_jobs` in the demo).
It races with reports by design and wins only when the vehicle is still silent:
see mark_offline.
"""

from django.db import transaction
from django.utils import timezone

from fleet.live import send_to_farm
from tasks.services import expire_waiting
from vehicles import rules
from vehicles.models import Vehicle


def sweep(now=None) -> list[int]:
    """Mark every silent vehicle offline and settle cleared conditions; the ids marked."""
    now = now or timezone.now()
    silent = Vehicle.objects.gone_silent(now).values_list("id", flat=True)
    marked = [vehicle_id for vehicle_id in silent if mark_offline(vehicle_id, now)]
    rules.settle(now)
    expire_waiting(now)
    return marked


def mark_offline(vehicle_id: int, now) -> bool:
    """Flip one vehicle offline if it is still silent; True if this sweep did it."""
    with transaction.atomic():
        # A conditional UPDATE, not read-then-write: a report that arrives meanwhile holds
        # the row lock and sets last_seen, so this matches nothing and the vehicle stays
        # online. When it matches, the row stays locked until commit, so the next report
        # waits and then sees online=False (and counts as "back").
        flipped = Vehicle.objects.gone_silent(now).filter(pk=vehicle_id).update(online=False)
        if not flipped:
            return False
        vehicle = Vehicle.objects.select_related("farm").get(pk=vehicle_id)
        rules.went_offline(vehicle, now)
        send_to_farm(vehicle.farm_id, "vehicle", vehicle.live_state())
    return True
