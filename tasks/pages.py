"""The upload page: pick a file, watch it upload, see it on the map, then save."""

from django.conf import settings
from django.contrib.auth.decorators import login_required
from django.shortcuts import get_object_or_404, render

from fleet.models import CAN_COMMAND
from fleet.permissions import farms_of
from tasks.models import Purpose


@login_required
def upload(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    role = farm.role_of(request.user)
    leaflet = settings.LEAFLET_CONFIG
    config = {
        "farm": {
            "slug": farm.slug,
            "name": farm.name,
            "lat": farm.lat,
            "lon": farm.lon,
            "boundary": farm.boundary,
        },
        "can_upload": role in CAN_COMMAND,
        "max_bytes": settings.UPLOAD_MAX_BYTES,
        "tiles": [
            {"name": name, "url": url, "options": options}
            for name, url, options in leaflet.get("TILES", [])
        ],
        "zoom": leaflet.get("DEFAULT_ZOOM", 15),
        "fields": list(farm.fields.values("id", "name")),
    }
    context = {"farm": farm, "role": role, "config": config, "purposes": Purpose.choices}
    return render(request, "tasks/upload.html", context)
