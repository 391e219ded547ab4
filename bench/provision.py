"""Records the benchmarks need: the demo farm, more vehicles with keys, a farmer's session.

Runs inside the suite process, whose Django settings point at the configuration's
own throwaway database.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

from django.contrib.auth import BACKEND_SESSION_KEY, HASH_SESSION_KEY, SESSION_KEY, get_user_model
from django.contrib.sessions.backends.db import SessionStore
from django.core.management import call_command
from django.middleware.csrf import _get_new_csrf_string

from bench.load import Agent
from fleet.models import Farm
from vehicles.models import Vehicle, VehicleKey

FARM_SLUG = "apelsvoll"


@dataclass
class Farmer:
    """Cookies and header for the farmer's browser: a logged-in session and a CSRF token."""

    session: str
    csrf: str

    def headers(self) -> dict[str, str]:
        return {
            "Cookie": f"sessionid={self.session}; csrftoken={self.csrf}",
            "X-CSRFToken": self.csrf,
        }


def demo_farm(tmp: Path) -> dict[str, Agent]:
    """The migrated database with the demo farm; its three vehicles as agents."""
    call_command("migrate", verbosity=0)
    keys_file = tmp / "keys.json"
    call_command("seed_demo", keys_file=keys_file, stdout=io.StringIO())
    keys = json.loads(keys_file.read_text())
    vehicles = Vehicle.objects.filter(farm__slug=FARM_SLUG, name__in=keys)
    return {v.name: Agent(v.id, v.name, keys[v.name]) for v in vehicles}


def bench_vehicles(prefix: str, count: int, kind: str = "manned_tractor") -> list[Agent]:
    """`count` more vehicles on the demo farm, each with its own key."""
    farm = Farm.objects.get(slug=FARM_SLUG)
    agents = []
    for n in range(count):
        vehicle, _ = Vehicle.objects.get_or_create(
            farm=farm, name=f"{prefix} {n:03d}", defaults={"kind": kind}
        )
        _, secret = VehicleKey.issue(vehicle, label="bench")
        agents.append(Agent(vehicle.id, vehicle.name, secret))
    return agents


def farmer() -> Farmer:
    """A logged-in session for the demo farmer, as the browser would hold after login."""
    user = get_user_model().objects.get(username="farmer")
    session = SessionStore()
    session[SESSION_KEY] = str(user.pk)
    session[BACKEND_SESSION_KEY] = "django.contrib.auth.backends.ModelBackend"
    session[HASH_SESSION_KEY] = user.get_session_auth_hash()
    session.create()
    return Farmer(session.session_key, _get_new_csrf_string())
