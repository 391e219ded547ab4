"""What every server-rendered page of a farm hands its top bar and its scripts, for the
pages of every app (fleet, tasks, the work records)."""

from django.conf import settings
from django.utils import timezone
from django.utils.translation import gettext

from fleet.models import CAN_COMMAND, CAN_MANAGE, Role
from fleet.permissions import farms_of
from vehicles import said
from vehicles.commands import MOTION_COMMANDS, Kind
from vehicles.models import MAX_SPEED_MPS


def farm_context(request, farm, **config) -> dict:
    """What every page of a farm needs: its top bar (with Stop all) and the scripts' config."""
    role = farm.role_of(request.user)
    return {
        "farm": farm,
        "role": role,
        "role_label": Role(role).label if role else "",
        "farm_zone": settings.FARM_TIME_ZONE,  # times on server-rendered pages
        "farms": farms_of(request.user).order_by("name"),
        "config": page_config(farm, role) | config,
    }


def page_config(farm, role: str | None) -> dict:
    """What the page's scripts need to start, handed over as JSON in the page."""
    leaflet = settings.LEAFLET_CONFIG
    return {
        "farm": {
            "slug": farm.slug,
            "name": farm.name,
            "lat": farm.lat,
            "lon": farm.lon,
            "boundary": farm.boundary,
        },
        "role": role,
        "role_label": Role(role).label if role else "",
        "can_command": role in CAN_COMMAND,
        "can_manage": role in CAN_MANAGE,
        "tiles": [
            {"name": gettext(name), "url": url, "options": options}
            for name, url, options in leaflet.get("TILES", [])
        ],
        "zoom": leaflet.get("DEFAULT_ZOOM", 15),
        "offline_after": settings.OFFLINE_AFTER,
        "offline_command_wait": settings.OFFLINE_COMMAND_WAIT,
        "live_path": f"/ws/farms/{farm.slug}/live/",
        "kinds": {kind.value: kind.label for kind in Kind},
        "today": timezone.now().date().isoformat(),  # the work records' day (UTC)
        # Motion commands ask the farmer to confirm; Stop never does.
        "motion_commands": sorted(str(command) for command in MOTION_COMMANDS),
        "max_speed_kmh": round(MAX_SPEED_MPS * 3.6),
        "said": said.for_pages(),  # events and vehicles' words in the page's language
    }
