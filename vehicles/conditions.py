"""A vehicle's conditions (offline, battery low, outside the fence, ...) with hysteresis.

One row per vehicle and condition remembers two things: what was last observed
(`active`, since `changed_at`) and what the farmer was last told (`announced`).
A condition that comes on is announced at once (or, for a rule with an onset
delay, once it has held that long); one that clears must stay clear for
settings.EVENT_SETTLE before it is announced (or re-armed, for conditions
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
    def pending(self, now, onset_delays: dict[str, float]):
        """Conditions the sweep must look at: cleared ones whose quiet time is over, and
        ones that come on only after a delay (`onset_delays`, by name) once it passed."""
        cutoff = now - timedelta(seconds=settings.EVENT_SETTLE)
        due = Q(active=False, announced=True, changed_at__lte=cutoff)
        for name, delay_s in onset_delays.items():
            due |= Q(
                name=name,
                active=True,
                announced=False,
                changed_at__lte=now - timedelta(seconds=delay_s),
            )
        return self.filter(due)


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

    def observe(self, active: bool, now, subject: str = "", delay_s: float = 0.0) -> bool:
        """Record an observation; True when the condition has just come on and is news.

        With `delay_s` an onset is news only once it has held that long (the sweep
        announces it then, see settle)."""
        if subject != self.subject:
            # A new subject (another task's field) starts from what is seen, unannounced:
            # a robot that starts outside its field has not left it.
            self.subject, self.active, self.changed_at = subject, active, now
            self.announced, self.announced_at = active, now if active else None
            self.save()
            return False
        if active != self.active:
            self.active, self.changed_at = active, now
        onset = self._due_on(now, delay_s)
        if onset:
            self.announced, self.announced_at = True, now
        self.save()
        return onset

    def settle(self, now, delay_s: float = 0.0) -> str | None:
        """What the passing of time decided: "on" (a delayed onset is due), "off" (it
        stayed clear long enough: announce or re-arm), or None."""
        if self._due_on(now, delay_s):
            self.announced, self.announced_at = True, now
        elif self._due_off(now):
            self.announced, self.announced_at = False, now
        else:
            return None
        self.save(update_fields=["announced", "announced_at"])
        return "on" if self.announced else "off"

    def _due_on(self, now, delay_s: float) -> bool:
        held = now - self.changed_at >= timedelta(seconds=delay_s)
        return self.active and not self.announced and held

    def _due_off(self, now) -> bool:
        quiet = now - self.changed_at >= timedelta(seconds=settings.EVENT_SETTLE)
        return not self.active and self.announced and quiet
