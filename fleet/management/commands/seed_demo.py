"""The demo farm from the paper: fields, the charging station, three vehicles and a login.

Running it twice changes nothing: records are looked up by name, and keys in an
existing keys file are kept while they still work.
"""

import json
from pathlib import Path

from django.contrib.auth import get_user_model
from django.core.management.base import BaseCommand
from django.db import transaction

from agents import demo_farm
from fleet.models import Farm, Field, Membership, Place, PlaceKind, Role
from fleet.notifications import choose_email_kinds
from vehicles.models import Vehicle, VehicleKey, hash_key

DEMO_USER, DEMO_PASSWORD = "farmer", "apelsvoll"


class Command(BaseCommand):
    help = "Create the demo farm (slug apelsvoll) and write {vehicle name: key} to a keys file."

    def add_arguments(self, parser):
        parser.add_argument("--keys-file", type=Path, help="Where to write the vehicles' keys")

    def handle(self, *args, keys_file: Path | None = None, **options):
        with transaction.atomic():
            farm = self._farm()
            self._fields(farm)
            self._places(farm)
            vehicles = self._vehicles(farm)
            self._login(farm)
            keys = self._keys(vehicles, keys_file)
        if keys_file:
            keys_file.parent.mkdir(parents=True, exist_ok=True)
            keys_file.write_text(json.dumps(keys, indent=2, ensure_ascii=False) + "\n")
            keys_file.chmod(0o600)
        self.stdout.write(f"Demo farm '{farm.slug}' ready. Log in as {DEMO_USER} / {DEMO_PASSWORD}")

    def _farm(self) -> Farm:
        fence = [[lon, lat] for lat, lon in (demo_farm.latlon(*p) for p in demo_farm.FENCE_M)]
        farm, _ = Farm.objects.get_or_create(
            slug="apelsvoll",
            defaults={
                "name": "NIBIO Apelsvoll",
                "lat": demo_farm.YARD_LAT,
                "lon": demo_farm.YARD_LON,
                "boundary": {"type": "Polygon", "coordinates": [fence + [fence[0]]]},
            },
        )
        return farm

    def _fields(self, farm: Farm) -> None:
        for spec in demo_farm.FIELDS:
            if Field.objects.filter(farm=farm, name=spec.name).exists():
                continue
            ring = [[lon, lat] for lat, lon in spec.ring_latlon()]
            entry, exit_ = demo_farm.latlon(*spec.entry_m), demo_farm.latlon(*spec.exit_m)
            field = Field(
                farm=farm,
                name=spec.name,
                headland_m=spec.headland_m,
                boundary={"type": "Polygon", "coordinates": [ring + [ring[0]]]},
                entry_lat=entry[0],
                entry_lon=entry[1],
                exit_lat=exit_[0],
                exit_lon=exit_[1],
            )
            field.clean()
            field.save()

    def _places(self, farm: Farm) -> None:
        for name, kind, at in (
            ("Charging station", PlaceKind.CHARGING_STATION, demo_farm.CHARGING_STATION_M),
            ("Yard parking", PlaceKind.PARKING, demo_farm.PARKING_M),
        ):
            lat, lon = demo_farm.latlon(*at)
            Place.objects.get_or_create(
                farm=farm,
                name=name,
                defaults={"kind": kind, "lat": lat, "lon": lon, "radius_m": 6.0},
            )

    def _vehicles(self, farm: Farm) -> dict[str, Vehicle]:
        vehicles = {}
        for name, (_, kind, _, _) in demo_farm.VEHICLES.items():
            speed = demo_farm.ROBOT_MAX_SPEED_MPS if kind == "robot_tractor" else 3.0
            vehicles[name], _ = Vehicle.objects.get_or_create(
                farm=farm,
                name=name,
                defaults={
                    "kind": kind,
                    "max_speed_mps": speed,
                    "model": "demo (simulated)",
                    # The tractor's rows are two 7 m strips apart: its own and a follower's.
                    "implement_width_m": 7.0,
                },
            )
        return vehicles

    def _login(self, farm: Farm) -> None:
        user, created = get_user_model().objects.get_or_create(username=DEMO_USER)
        if created:
            user.set_password(DEMO_PASSWORD)
            user.is_staff = user.is_superuser = True  # the demo's farmer also sees the admin
            user.save()
        membership, created = Membership.objects.get_or_create(
            user=user, farm=farm, defaults={"role": Role.OWNER}
        )
        if created:
            # What a farmer wants to hear about without watching the map (the console
            # e-mail backend prints them in the demo).
            choose_email_kinds(
                membership,
                ["offline", "battery_low", "left_boundary", "leader_lost", "task_failed"],
            )

    def _keys(self, vehicles: dict[str, Vehicle], keys_file: Path | None) -> dict[str, str]:
        old = {}
        if keys_file and keys_file.exists():
            try:
                old = json.loads(keys_file.read_text())
            except ValueError:
                old = {}
        keys = {}
        for name, vehicle in vehicles.items():
            secret = old.get(name)
            if not (
                isinstance(secret, str)
                and VehicleKey.objects.usable()
                .filter(vehicle=vehicle, hashed=hash_key(secret))
                .exists()
            ):
                if keys_file is None:
                    continue
                _, secret = VehicleKey.issue(vehicle, label="seed_demo")
            keys[name] = secret
        return keys
