"""Server-rendered pages: the farm dashboard (the live map) and the fleet page.

The pages only frame the work: the map and the fleet page fill themselves from
the farmer API and the live socket, so the browser and any other client see
the same rules. Every page needs a login and is scoped to the caller's farms
(another farm's page is a 404, not a 403 that would tell it exists).
"""

from django.contrib.auth.decorators import login_required
from django.shortcuts import get_object_or_404, redirect, render

from fleet.page_context import farm_context
from fleet.permissions import farms_of


@login_required
def home(request):
    farm = farms_of(request.user).order_by("name").first()
    if farm is None:
        return render(request, "fleet/no_farm.html", status=200)
    return redirect("dashboard", slug=farm.slug)


@login_required
def dashboard(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    return render(request, "fleet/dashboard.html", farm_context(request, farm))


@login_required
def fleet(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    return render(request, "fleet/fleet.html", farm_context(request, farm))
