"""E-mail notifications: members choose event kinds; a job mails them on commit."""

import pytest
from django.core import mail
from django.db import transaction

from fleet.jobs import notify_event
from fleet.models import Membership
from fleet.notifications import UnknownKind, choose_email_kinds, email_kinds, recipients
from vehicles import rules
from vehicles.models import EventKind
from vehicles.said import Words


@pytest.fixture
def mailboxes(world):
    for user in (world.owner, world.operator, world.viewer, world.outsider):
        user.email = f"{user.username}@example.org"
        user.save()
    return world


LOW = Words("battery_low", {"vehicle": "Alsvinn", "battery": 20})


def membership(world, user, farm=None) -> Membership:
    return Membership.objects.get(user=user, farm=farm or world.farm_a)


def battery_low(world, django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=True):
        return rules.record(
            EventKind.BATTERY_LOW,
            Words("battery_low", {"vehicle": "Alsvinn", "battery": 20}),
            farm_id=world.farm_a.id,
            vehicle=world.robot,
        )


def test_a_member_gets_the_kinds_they_chose_and_no_others(
    mailboxes, django_capture_on_commit_callbacks
):
    world = mailboxes
    choose_email_kinds(membership(world, world.operator), [EventKind.BATTERY_LOW])
    choose_email_kinds(membership(world, world.viewer), [EventKind.OFFLINE])
    battery_low(world, django_capture_on_commit_callbacks)
    assert [m.to for m in mail.outbox] == [["operator@example.org"]]
    assert "Battery low" in mail.outbox[0].subject and "Farm A" in mail.outbox[0].subject
    assert "Alsvinn battery at 20 %" in mail.outbox[0].body


def test_another_farms_member_never_gets_this_farms_events(
    mailboxes, django_capture_on_commit_callbacks
):
    world = mailboxes
    choose_email_kinds(membership(world, world.outsider, world.farm_b), [EventKind.BATTERY_LOW])
    battery_low(world, django_capture_on_commit_callbacks)
    assert mail.outbox == []


def test_each_recipient_gets_their_own_message(mailboxes, django_capture_on_commit_callbacks):
    world = mailboxes
    for user in (world.owner, world.operator):
        choose_email_kinds(membership(world, user), [EventKind.BATTERY_LOW])
    battery_low(world, django_capture_on_commit_callbacks)
    assert sorted(m.to[0] for m in mail.outbox) == ["operator@example.org", "owner@example.org"]
    assert all(len(m.to) == 1 for m in mail.outbox)


def test_a_member_without_an_address_is_skipped(world):
    choose_email_kinds(membership(world, world.owner), [EventKind.BATTERY_LOW])
    event = rules.record(EventKind.BATTERY_LOW, LOW, farm_id=world.farm_a.id)
    assert recipients(event) == []
    assert notify_event(event.id) == 0


def test_nothing_is_mailed_for_an_event_that_was_rolled_back(
    mailboxes, django_capture_on_commit_callbacks
):
    world = mailboxes
    choose_email_kinds(membership(world, world.owner), [EventKind.BATTERY_LOW])
    with django_capture_on_commit_callbacks(execute=True):
        with pytest.raises(RuntimeError), transaction.atomic():
            rules.record(EventKind.BATTERY_LOW, LOW, farm_id=world.farm_a.id)
            raise RuntimeError("the report failed after all")
    assert mail.outbox == []


def test_choosing_replaces_the_previous_choice(world):
    owner = membership(world, world.owner)
    choose_email_kinds(owner, [EventKind.BATTERY_LOW, EventKind.OFFLINE])
    assert choose_email_kinds(owner, [EventKind.TASK_FAILED]) == [EventKind.TASK_FAILED]
    assert email_kinds(owner) == [EventKind.TASK_FAILED]


def test_an_unknown_kind_refuses_the_whole_choice(world):
    owner = membership(world, world.owner)
    choose_email_kinds(owner, [EventKind.OFFLINE])
    with pytest.raises(UnknownKind):
        choose_email_kinds(owner, [EventKind.BATTERY_LOW, "tractor_on_fire"])
    assert email_kinds(owner) == [EventKind.OFFLINE]


def test_the_job_for_a_deleted_event_sends_nothing(world):
    assert notify_event(987654) == 0


URL = "/api/v1/farms/farm-a/notifications"


def test_a_member_reads_and_replaces_their_choice_through_the_api(mailboxes):
    world = mailboxes
    client = world.client(world.viewer)
    assert client.get(URL).json() == {"email_kinds": [], "email": "viewer@example.org"}
    answer = client.put(URL, {"email_kinds": ["offline", "task_failed"]}, format="json")
    assert answer.status_code == 200
    assert answer.json()["email_kinds"] == ["offline", "task_failed"]
    assert email_kinds(membership(world, world.viewer)) == ["offline", "task_failed"]
    assert email_kinds(membership(world, world.owner)) == []


def test_the_api_refuses_an_unknown_kind_and_outsiders(world):
    owner = world.client(world.owner)
    assert owner.put(URL, {"email_kinds": ["nope"]}, format="json").status_code == 400
    assert world.client(world.outsider).get(URL).status_code == 404
    assert world.client().get(URL).status_code in (401, 403)
