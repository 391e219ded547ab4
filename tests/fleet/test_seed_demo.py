"""python manage.py seed_demo: the paper's farm, idempotent, with a keys file that works."""

import json

from django.core.management import call_command
from rest_framework.test import APIClient

from fleet.models import Farm, Field, Place
from vehicles.models import Vehicle, VehicleKey


def test_it_builds_the_demo_farm_and_running_twice_changes_nothing(db, tmp_path):
    keys_file = tmp_path / "keys.json"
    call_command("seed_demo", "--keys-file", str(keys_file))
    first_keys = json.loads(keys_file.read_text())
    counts = (
        Farm.objects.count(),
        Field.objects.count(),
        Place.objects.count(),
        Vehicle.objects.count(),
        VehicleKey.objects.count(),
    )
    call_command("seed_demo", "--keys-file", str(keys_file))
    assert json.loads(keys_file.read_text()) == first_keys
    assert counts == (
        Farm.objects.count(),
        Field.objects.count(),
        Place.objects.count(),
        Vehicle.objects.count(),
        VehicleKey.objects.count(),
    )
    farm = Farm.objects.get(slug="apelsvoll")
    assert abs(farm.lat - 60.8707) < 1e-9 and farm.utm_zone == 32
    kinds = dict(Vehicle.objects.values_list("name", "kind"))
    assert kinds == {
        "Arvaker": "manned_tractor",
        "Alsvinn": "robot_tractor",
        "ACS": "charging_station",
    }
    assert set(first_keys) == set(kinds)
    assert all(f.area_ha > 1 and f.entry() and f.exit() for f in Field.objects.all())


def test_its_keys_report_for_their_own_vehicle(db, tmp_path):
    keys_file = tmp_path / "keys.json"
    call_command("seed_demo", "--keys-file", str(keys_file))
    client = APIClient()
    client.credentials(HTTP_AUTHORIZATION=f"Bearer {json.loads(keys_file.read_text())['ACS']}")
    response = client.post("/api/agent/v1/report", {"boot_id": "boot-0001"}, format="json")
    assert response.status_code == 200
    assert Vehicle.objects.get(name="ACS").online


def test_the_demo_login_reaches_the_dashboard(client, db):
    call_command("seed_demo")
    # Through the log-in form, as a person logs in (the throttle needs the request).
    answer = client.post("/login/", {"username": "farmer", "password": "apelsvoll"})
    assert answer.status_code == 302
    response = client.get("/", follow=True)
    assert response.status_code == 200
    assert response.redirect_chain[-1][0] == "/farms/apelsvoll/"


def test_the_demo_farmer_hears_about_trouble_by_email(db):
    from fleet.models import Membership
    from fleet.notifications import email_kinds

    call_command("seed_demo")
    membership = Membership.objects.get(user__username="farmer")
    assert {"offline", "battery_low", "task_failed"} <= set(email_kinds(membership))
