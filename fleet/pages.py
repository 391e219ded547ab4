"""Server-rendered pages: the farm dashboard (the live map)."""

from django.contrib.auth.decorators import login_required
from django.shortcuts import get_object_or_404, redirect, render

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
    return render(request, "fleet/dashboard.html", {"farm": farm,
                                                    "role": farm.role_of(request.user)})
