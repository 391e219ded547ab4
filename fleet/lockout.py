"""The answer to a log-in from a name and address that django-axes has locked out."""

from django.conf import settings
from django.http import HttpRequest, HttpResponse
from django.shortcuts import render


def locked_out(request: HttpRequest, response: HttpResponse | None, credentials) -> HttpResponse:
    """429 with the log-in card saying how long the pause lasts (settings.AXES_COOLOFF_TIME)."""
    minutes = round(settings.AXES_COOLOFF_TIME * 60)
    username = (credentials or {}).get("username") or request.POST.get("username", "")
    answer = render(
        request,
        "registration/locked_out.html",
        {"username": username, "minutes": minutes},
        status=429,
    )
    answer["Retry-After"] = str(minutes * 60)
    return answer
