"""The upload page: pick a file, watch it upload, see it on the map, then save."""

from django.conf import settings
from django.contrib.auth.decorators import login_required
from django.shortcuts import get_object_or_404, render

from fleet.models import CAN_COMMAND
from fleet.page_context import farm_context
from fleet.permissions import farms_of
from tasks.models import Purpose


@login_required
def upload(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    context = farm_context(
        request,
        farm,
        can_upload=farm.role_of(request.user) in CAN_COMMAND,
        max_bytes=settings.UPLOAD_MAX_BYTES,
        fields=list(farm.fields.values("id", "name")),
    )
    context["purposes"] = Purpose.choices
    return render(request, "tasks/upload.html", context)
