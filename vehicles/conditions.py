"""A vehicle's conditions (offline, battery low, outside the fence, ...) with hysteresis.

One row per vehicle and condition remembers two things: what was last observed
(`active`, since `changed_at`) and what the farmer was last told (`announced`).
A condition that comes on is announced at once; one that clears must stay clear
for settings.EVENT_SETTLE before it is announced (or re-armed, for conditions
without an "all clear" event). So a link that flaps ten times in a minute gives
one "offline" and, once it holds, one "back online", not twenty events.

Rows change only under the vehicle's row lock (the report's transaction, or the
sweep's conditional UPDATE), so a report and a sweep cannot both announce.
"""

from datetime import timedelta

from django.conf import settings
from django.db import models
from django.db.models import Q


class ConditionQuerySet(models.QuerySet):
    def unsettled(self, now):
        """Cleared conditions still announced whose quiet time is over."""
        cutoff = now - timedelta(seconds=settings.EVENT_SETTLE)
        return self.filter(active=False, announced=True, changed_at__lte=cutoff)


class Condition(models.Model):
    vehicle = models.ForeignKey(
        "vehicles.Vehicle", on_delete=models.CASCADE, related_name="conditions"
    )
    name = models.CharField(max_length=32)
    subject = models.CharField(
        max_length=64, blank=True, help_text="What the condition is about, e.g. the task's field"
    )
    active = models.BooleanField(default=False, help_text="As last observed")
    changed_at = models.DateTimeField(help_text="When the observation last changed")
    announced = models.BooleanField(default=False, help_text="As the farmer was last told")
    announced_at = models.DateTimeField(null=True, blank=True)

    objects = ConditionQuerySet.as_manager()

    class Meta:
        app_label = "vehicles"
        constraints = [
            models.UniqueConstraint(fields=["vehicle", "name"], name="condition_once"),
        ]
        indexes = [
            models.Index(
                fields=["announced", "active"],
                name="condition_unsettled",
                condition=Q(announced=True, active=False),
            ),
        ]

    def __str__(self) -> str:
        return f"{self.vehicle_id}/{self.name}: {'on' if self.active else 'off'}"

    def observe(self, active: bool, now, subject: str = "") -> bool:
        """Record an observation; True when the condition has just come on and is news."""
        if subject != self.subject:
            # A new subject (another task's field) starts from what is seen, unannounced:
            # a robot that starts outside its field has not left it.
            self.subject, self.active, self.changed_at = subject, active, now
            self.announced, self.announced_at = active, now if active else None
            self.save()
            return False
        if active != self.active:
            self.active, self.changed_at = active, now
        onset = active and not self.announced
        if onset:
            self.announced, self.announced_at = True, now
        self.save()
        return onset

    def settle(self, now) -> bool:
        """Clear the announcement once the condition stayed off long enough; True if done."""
        quiet = now - self.changed_at >= timedelta(seconds=settings.EVENT_SETTLE)
        if self.active or not self.announced or not quiet:
            return False
        self.announced, self.announced_at = False, now
        self.save(update_fields=["announced", "announced_at"])
        return True
