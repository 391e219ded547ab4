"""E-mail notifications: each member chooses which kinds of event reach them.

The e-mail is sent by a job (fleet.jobs.notify_event) queued on commit, so a
report's answer never waits for a mail server and a rolled-back event is never
mailed. The backend comes from settings (console in the demo, SMTP in production).
"""

from django.conf import settings
from django.contrib.auth import get_user_model
from django.core.mail import send_mass_mail
from django.db import transaction
from django.utils import translation

from fleet.models import Membership, NotificationPreference
from vehicles.models import Event, EventKind


class UnknownKind(ValueError):
    """A kind of event that does not exist."""


def email_kinds(membership: Membership) -> list[str]:
    """The kinds of event this member gets by e-mail."""
    return sorted(
        membership.notification_preferences.filter(by_email=True).values_list(
            "event_kind", flat=True
        )
    )


@transaction.atomic
def choose_email_kinds(membership: Membership, kinds: list[str]) -> list[str]:
    """Replace the member's choice; an unknown kind refuses the whole change."""
    unknown = sorted(set(kinds) - set(EventKind.values))
    if unknown:
        raise UnknownKind(f"unknown event kinds: {', '.join(unknown)}")
    membership.notification_preferences.exclude(event_kind__in=kinds).delete()
    for kind in set(kinds):
        NotificationPreference.objects.update_or_create(
            membership=membership, event_kind=kind, defaults={"by_email": True}
        )
    return email_kinds(membership)


def recipients(event: Event) -> list[str]:
    """Addresses of the farm's members who chose this kind of event."""
    users = (
        get_user_model()
        .objects.filter(
            memberships__farm_id=event.farm_id,
            memberships__notification_preferences__event_kind=event.kind,
            memberships__notification_preferences__by_email=True,
            is_active=True,
        )
        .exclude(email="")
    )
    return sorted(set(users.values_list("email", flat=True)))


def send_event_email(event: Event) -> int:
    """Mail the event to everyone who asked for it; the number of messages sent."""
    addresses = recipients(event)
    if not addresses:
        return 0
    # In the site's language, whichever thread sends it (a job, or a request's on-commit
    # hook in its reader's language): a member's own language is not known here.
    with translation.override(settings.LANGUAGE_CODE):
        subject = f"[{event.farm.name}] {event.get_kind_display()}"
        body = f"{event.text()}\n\n{event.time:%Y-%m-%d %H:%M:%S} UTC\n"
    # One message each: members of a farm do not see each other's addresses.
    messages = [(subject, body, settings.DEFAULT_FROM_EMAIL, [to]) for to in addresses]
    return send_mass_mail(messages, fail_silently=False)
