"""python manage.py vehicle_key: a new key printed alone, for provisioning."""

import io

import pytest
from django.core.management import CommandError, call_command

from vehicles.models import VehicleKey, hash_key


def test_it_prints_a_working_key_alone(world):
    out = io.StringIO()
    call_command("vehicle_key", "--farm", "farm-a", "--vehicle", "Alsvinn", stdout=out)
    secret = out.getvalue().strip()
    assert "\n" not in secret and secret.startswith("fk_")
    key = VehicleKey.objects.get(hashed=hash_key(secret))
    assert key.vehicle == world.robot
    assert secret not in str(key.__dict__)  # only the hash is stored


def test_an_unknown_vehicle_is_a_clear_error(world):
    with pytest.raises(CommandError, match="no vehicle named 'Nope' on farm 'farm-a'"):
        call_command("vehicle_key", "--farm", "farm-a", "--vehicle", "Nope")
