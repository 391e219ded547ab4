"""Log-in throttling (django-axes): wrong passwords pause a name at an address, clearly."""

from datetime import timedelta

import pytest
import time_machine
from django.conf import settings
from django.contrib.auth import get_user_model
from django.test import Client
from django.utils import timezone

pytestmark = pytest.mark.django_db

PASSWORD = "right-pass-123"


@pytest.fixture
def farmer():
    return get_user_model().objects.create_user("farmer", password=PASSWORD)


def log_in(password: str, address: str = "192.0.2.10", username: str = "farmer"):
    client = Client(REMOTE_ADDR=address)
    answer = client.post("/login/", {"username": username, "password": password})
    return answer, "_auth_user_id" in client.session


def test_twenty_wrong_passwords_pause_the_right_one_for_the_lock_out(farmer):
    for _ in range(20):
        answer, logged_in = log_in("guess")
        assert not logged_in
    answer, logged_in = log_in(PASSWORD)
    assert not logged_in
    assert answer.status_code == 429
    page = answer.content.decode()
    minutes = round(settings.AXES_COOLOFF_TIME * 60)
    assert "Too many wrong passwords" in page and f"paused for {minutes} minutes" in page
    assert "even with the right password" in page
    assert answer["Retry-After"] == str(minutes * 60)
    with time_machine.travel(timezone.now() + timedelta(minutes=minutes + 1)):
        answer, logged_in = log_in(PASSWORD)
    assert logged_in and answer.status_code == 302


def test_the_pause_holds_for_the_name_at_that_address_only(farmer):
    for _ in range(settings.AXES_FAILURE_LIMIT):
        log_in("guess")
    assert log_in(PASSWORD)[0].status_code == 429
    # Someone guessing from elsewhere cannot lock the farmer out of the farm office.
    assert log_in(PASSWORD, address="198.51.100.7")[1]


def test_a_few_wrong_passwords_then_the_right_one_log_in(farmer):
    for _ in range(settings.AXES_FAILURE_LIMIT - 1):
        answer, _ = log_in("guess")
        assert answer.status_code == 200 and b"do not match" in answer.content
    assert log_in(PASSWORD)[1]
