"""Routes the robots drive and the tasks the farmer gives them."""

from datetime import timedelta

from django.conf import settings
from django.db import models
from django.db.models import Q
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from fleet.models import Farm, Field
from vehicles.commands import Command
from vehicles.models import Vehicle, iso_ms


class Purpose(models.TextChoices):
    WORK = "work", _("Work")
    TO_FIELD = "to_field", _("To field")
    TO_CHARGING_STATION = "to_charging_station", _("To charging station")


class Route(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="routes")
    name = models.CharField(max_length=100)
    purpose = models.CharField(max_length=24, choices=Purpose.choices, default=Purpose.WORK)
    field = models.ForeignKey(
        Field,
        null=True,
        blank=True,
        on_delete=models.SET_NULL,
        related_name="routes",
        help_text="The field this route leads to or works",
    )
    points = models.JSONField(help_text="[[lat, lon], ...] in driving order")
    speeds = models.JSONField(null=True, blank=True, help_text="m/s per point, or null")
    working_legs = models.JSONField(
        null=True,
        blank=True,
        help_text="[[[lat, lon], [lat, lon]], ...]: the legs the implement works (a plan's rows)",
    )
    length_m = models.FloatField(default=0.0)
    source_name = models.CharField(max_length=255, blank=True)
    source_format = models.CharField(max_length=20, blank=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.SET_NULL
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name"]
        constraints = [
            models.UniqueConstraint(fields=["farm", "name"], name="route_name_unique_per_farm"),
            models.CheckConstraint(
                condition=Q(purpose__in=Purpose.values), name="route_purpose_known"
            ),
        ]

    def __str__(self) -> str:
        return self.name

    @property
    def waypoint_count(self) -> int:
        return len(self.points)


class State(models.TextChoices):
    QUEUED = "queued", _("Queued")
    SENT = "sent", _("Sent")
    RUNNING = "running", _("Running")
    SUCCEEDED = "succeeded", _("Succeeded")
    FAILED = "failed", _("Failed")
    CANCELLED = "cancelled", _("Cancelled")
    SUPERSEDED = "superseded", _("Superseded")
    EXPIRED = "expired", _("Expired")


OPEN_STATES = [State.QUEUED, State.SENT, State.RUNNING]
FINISHED_STATES = [s for s in State.values if s not in OPEN_STATES]

# The task state machine: every change goes through Task.advance().
TRANSITIONS: dict[str, set[str]] = {
    State.QUEUED: {
        State.SENT,
        State.RUNNING,
        State.CANCELLED,
        State.SUPERSEDED,
        State.EXPIRED,
        State.FAILED,
    },
    State.SENT: {
        State.RUNNING,
        State.SUCCEEDED,
        State.FAILED,
        State.CANCELLED,
        State.SUPERSEDED,
        State.EXPIRED,
    },
    State.RUNNING: {State.SUCCEEDED, State.FAILED, State.CANCELLED, State.SUPERSEDED},
}


class BadTransition(Exception):
    pass


class TaskQuerySet(models.QuerySet):
    def open(self):
        return self.filter(state__in=OPEN_STATES)

    def for_user(self, user):
        return self.filter(vehicle__farm__memberships__user=user)


class Task(models.Model):
    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="tasks")
    kind = models.CharField(max_length=32, choices=Command.choices)
    params = models.JSONField(default=dict, blank=True)
    route = models.ForeignKey(Route, null=True, blank=True, on_delete=models.SET_NULL)
    field = models.ForeignKey(Field, null=True, blank=True, on_delete=models.SET_NULL)
    leader = models.ForeignKey(
        Vehicle, null=True, blank=True, on_delete=models.SET_NULL, related_name="led_tasks"
    )
    station = models.ForeignKey(
        Vehicle, null=True, blank=True, on_delete=models.SET_NULL, related_name="station_tasks"
    )
    state = models.CharField(max_length=12, choices=State.choices, default=State.QUEUED)
    revision = models.PositiveIntegerField()
    progress = models.FloatField(default=0.0)
    message = models.TextField(blank=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.SET_NULL
    )
    created_at = models.DateTimeField(default=timezone.now)
    updated_at = models.DateTimeField(auto_now=True)
    sent_at = models.DateTimeField(null=True, blank=True)
    started_at = models.DateTimeField(null=True, blank=True)
    finished_at = models.DateTimeField(null=True, blank=True)
    expires_at = models.DateTimeField()

    objects = TaskQuerySet.as_manager()

    class Meta:
        ordering = ["-id"]
        indexes = [models.Index(fields=["vehicle", "state"], name="task_open_per_vehicle")]
        constraints = [
            models.CheckConstraint(condition=Q(state__in=State.values), name="task_state_known"),
            models.CheckConstraint(
                condition=Q(progress__gte=0) & Q(progress__lte=1), name="task_progress_0_1"
            ),
            models.UniqueConstraint(fields=["vehicle", "revision"], name="task_revision_once"),
        ]

    def __str__(self) -> str:
        return f"{self.get_kind_display()} for {self.vehicle} ({self.state})"

    @staticmethod
    def default_expiry():
        return timezone.now() + timedelta(seconds=settings.DIRECTIVE_TTL)

    def is_open(self) -> bool:
        return self.state in OPEN_STATES

    def is_expired(self, now=None) -> bool:
        return (now or timezone.now()) >= self.expires_at

    def advance(self, state: str, *, by=None, reason: str = "") -> "TaskEvent":
        """Move to `state`, recording who and why; refuse a change the machine forbids."""
        if state not in TRANSITIONS.get(self.state, set()):
            raise BadTransition(f"a {self.state} task cannot become {state}")
        now = timezone.now()
        event = TaskEvent(task=self, from_state=self.state, to_state=state, by=by, reason=reason)
        self.state = state
        if state == State.SENT:
            self.sent_at = now
        elif state == State.RUNNING:
            self.started_at = self.started_at or now
        elif state in FINISHED_STATES:
            self.finished_at = now
        self.save()
        event.save()
        return event

    def directive(self) -> dict:
        return {
            "task_id": self.id,
            "revision": self.revision,
            "kind": self.kind,
            "params": self.params,
            "expires_at": iso_ms(self.expires_at),
        }

    def as_message(self) -> dict:
        return {
            "id": self.id,
            "vehicle": self.vehicle_id,
            "kind": self.kind,
            "state": self.state,
            "progress": self.progress,
            "message": self.message,
            "revision": self.revision,
            "route": self.route_id,
            "field": self.field_id,
            "leader": self.leader_id,
            "station": self.station_id,
            "created_at": iso_ms(self.created_at),
            "finished_at": iso_ms(self.finished_at),
            "expires_at": iso_ms(self.expires_at),  # a command waiting gives up then
        }


class TaskEvent(models.Model):
    task = models.ForeignKey(Task, on_delete=models.CASCADE, related_name="history")
    from_state = models.CharField(max_length=12)
    to_state = models.CharField(max_length=12)
    at = models.DateTimeField(default=timezone.now)
    by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.SET_NULL
    )
    reason = models.TextField(blank=True)

    class Meta:
        ordering = ["at", "id"]

    def __str__(self) -> str:
        return f"{self.from_state} -> {self.to_state}"


# The work records are models of this app; they live in tasks.work.
from tasks.work.models import WorkArea, WorkCursor, WorkRecord, WorkSwath  # noqa: E402, F401
