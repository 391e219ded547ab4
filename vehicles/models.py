"""Vehicles, their keys, what they report (telemetry, camera) and what happened (events)."""

import hashlib
import secrets
from datetime import datetime, timedelta

from django.conf import settings
from django.db import models
from django.db.models import Max, Q
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from agents.protocol import wire_time
from fleet.models import Farm
from vehicles import said
from vehicles.commands import COMMANDS_BY_KIND, Kind

MAX_IMPLEMENT_WIDTH_M = 60.0
MAX_SPEED_MPS = 15.0  # a speed limit above this is a typing error (54 km/h)


def offline_cutoff(now: datetime | None = None) -> datetime:
    """A vehicle whose last report is older than this is offline (OFFLINE_AFTER)."""
    return (now or timezone.now()) - timedelta(seconds=settings.OFFLINE_AFTER)


# What a report changes in the vehicle's row; everything else (stop, revision)
# belongs to the farmer's commands and the report path (vehicles/agent/writes.py)
# never writes it; the admin shows these read-only.
REPORTED = (
    "lat",
    "lon",
    "heading",
    "speed",
    "battery",
    "state",
    "extras",
    "last_seen",
    "sample_time",
    "online",
    "boot_id",
    "acked_seq",
    "m2m_host",
    "m2m_port",
)


class VehicleQuerySet(models.QuerySet):
    def gone_silent(self, now: datetime | None = None) -> "VehicleQuerySet":
        """Vehicles still marked online that are offline by the rule (is_online)."""
        return self.filter(online=True, last_seen__lt=offline_cutoff(now))


class Vehicle(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="vehicles")
    name = models.CharField(max_length=50)
    kind = models.CharField(max_length=20, choices=Kind.choices)
    model = models.CharField(max_length=100, blank=True)
    max_speed_mps = models.FloatField(default=1.8, help_text="Upper speed limit, m/s")
    # The implement it carries: the work records' swath (tasks.work) is this wide.
    implement_name = models.CharField(max_length=100, blank=True)
    implement_width_m = models.FloatField(
        default=3.0, help_text="Working width of the implement, m (over 0, at most 60)"
    )
    implement_offset_m = models.FloatField(
        default=0.0, help_text="How far right of the vehicle the implement's centre runs, m"
    )
    battery_capacity_kwh = models.FloatField(
        null=True, blank=True, help_text="Usable battery capacity, kWh (for energy used)"
    )
    # Last known state, updated by every report.
    lat = models.FloatField(null=True, blank=True)
    lon = models.FloatField(null=True, blank=True)
    heading = models.FloatField(null=True, blank=True, help_text="Compass degrees")
    speed = models.FloatField(null=True, blank=True, help_text="m/s")
    battery = models.FloatField(null=True, blank=True, help_text="Percent")
    state = models.CharField(max_length=32, default="unknown")
    extras = models.JSONField(default=dict, blank=True)
    last_seen = models.DateTimeField(null=True, blank=True, help_text="Last report received")
    sample_time = models.DateTimeField(null=True, blank=True, help_text="Newest sample's time")
    # Online is one rule, is_online(); this flag is what the farmer was last told: the
    # liveness sweep flips it when the rule says offline and records the Event, and the
    # next report flips it back ("back online").
    online = models.BooleanField(default=False)
    boot_id = models.CharField(max_length=64, blank=True)
    acked_seq = models.BigIntegerField(null=True, blank=True)
    m2m_host = models.CharField(max_length=100, blank=True)
    m2m_port = models.PositiveIntegerField(null=True, blank=True)
    # Stop is level-triggered: it holds until the farmer gives another command.
    stop_requested = models.BooleanField(default=False)
    # Who stopped it, when and how ("Stop" or "Stop all"): the cab and the menus say so.
    stopped_at = models.DateTimeField(null=True, blank=True)
    stopped_by = models.CharField(max_length=150, blank=True)
    stop_reason = models.CharField(max_length=20, blank=True)
    # Bumped on every command so the vehicle can ignore anything older.
    revision = models.PositiveIntegerField(default=0)
    created_at = models.DateTimeField(auto_now_add=True)

    objects = VehicleQuerySet.as_manager()

    class Meta:
        ordering = ["farm", "name"]
        constraints = [
            models.UniqueConstraint(fields=["farm", "name"], name="vehicle_name_unique_per_farm"),
            models.CheckConstraint(condition=Q(kind__in=Kind.values), name="vehicle_kind_known"),
            models.CheckConstraint(condition=Q(max_speed_mps__gt=0), name="vehicle_speed_positive"),
            models.CheckConstraint(
                condition=Q(implement_width_m__gt=0) & Q(implement_width_m__lte=60),
                name="vehicle_implement_width_0_60",
            ),
        ]

    def __str__(self) -> str:
        return self.name

    def commands(self) -> list[str]:
        return list(COMMANDS_BY_KIND[self.kind])

    def is_online(self, now: datetime | None = None) -> bool:
        """It reported within OFFLINE_AFTER seconds: the one definition of online."""
        return self.last_seen is not None and self.last_seen >= offline_cutoff(now)

    def m2m(self) -> dict | None:
        if not self.m2m_host or not self.m2m_port:
            return None
        return {"host": self.m2m_host, "port": self.m2m_port}

    def live_state(self) -> dict:
        """What the map and the API show of a vehicle right now."""
        return {
            "id": self.id,
            "name": self.name,
            "kind": self.kind,
            "lat": self.lat,
            "lon": self.lon,
            "heading": self.heading,
            "speed": self.speed,
            "battery": self.battery,
            "state": self.state,
            "online": self.is_online(),
            "stop": self.stop_requested,
            "stopped": self.stop_note(),
            "waiting": (self.extras or {}).get("waiting") or None,
            "last_seen": iso_ms(self.last_seen),
            "commands": self.commands(),
        }

    def stop_note(self) -> dict | None:
        """The Stop in force, with who gave it and when; None when there is none."""
        if not self.stop_requested:
            return None
        return {"by": self.stopped_by, "at": iso_ms(self.stopped_at), "how": self.stop_reason}


def iso_ms(moment) -> str | None:
    """ISO 8601 UTC with milliseconds, as the wire wants it."""
    return None if moment is None else wire_time(moment)


KEY_PREFIX = "fk"


def hash_key(key: str) -> str:
    # Keys are 32 random bytes, so a fast hash is enough: no dictionary to guess from.
    return hashlib.sha256(key.encode()).hexdigest()


class VehicleKeyQuerySet(models.QuerySet):
    def usable(self):
        return self.filter(revoked_at__isnull=True)


class VehicleKey(models.Model):
    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="keys")
    prefix = models.CharField(max_length=16, help_text="The first characters, to recognise it")
    hashed = models.CharField(max_length=64, unique=True)
    label = models.CharField(max_length=100, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)
    revoked_at = models.DateTimeField(null=True, blank=True)
    last_used_at = models.DateTimeField(null=True, blank=True)

    objects = VehicleKeyQuerySet.as_manager()

    class Meta:
        ordering = ["-created_at"]

    def __str__(self) -> str:
        return f"{self.prefix}… ({self.vehicle})"

    @classmethod
    def issue(cls, vehicle: Vehicle, label: str = "") -> tuple["VehicleKey", str]:
        """A new key: the record, and the secret shown this once only."""
        secret = f"{KEY_PREFIX}_{secrets.token_urlsafe(32)}"
        key = cls.objects.create(
            vehicle=vehicle, prefix=secret[:10], hashed=hash_key(secret), label=label
        )
        return key, secret

    def revoke(self) -> None:
        if self.revoked_at is None:
            self.revoked_at = timezone.now()
            self.save(update_fields=["revoked_at"])


class TelemetryQuerySet(models.QuerySet):
    def for_track(self, vehicle, start=None, end=None):
        samples = self.filter(vehicle=vehicle, lat__isnull=False)
        if start is not None:
            samples = samples.filter(t__gte=start)
        if end is not None:
            samples = samples.filter(t__lte=end)
        return samples.order_by("t", "id")

    def highest_seq(self, vehicle, boot_id: str) -> int | None:
        return self.filter(vehicle=vehicle, boot_id=boot_id).aggregate(top=Max("seq"))["top"]


class TelemetrySample(models.Model):
    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="samples")
    boot_id = models.CharField(max_length=64)
    seq = models.BigIntegerField()
    t = models.DateTimeField()
    lat = models.FloatField(null=True)
    lon = models.FloatField(null=True)
    heading = models.FloatField(null=True)
    speed = models.FloatField(null=True)
    battery = models.FloatField(null=True)
    state = models.CharField(max_length=32, blank=True)
    extras = models.JSONField(null=True, blank=True)

    objects = TelemetryQuerySet.as_manager()

    class Meta:
        constraints = [
            # A re-sent sample is the same sample: it is never stored twice.
            models.UniqueConstraint(fields=["vehicle", "boot_id", "seq"], name="sample_once"),
        ]
        indexes = [models.Index(fields=["vehicle", "t"], name="sample_track")]

    def __str__(self) -> str:
        return f"{self.vehicle_id}/{self.boot_id}/{self.seq}"


class TrackHour(models.Model):
    """One vehicle's track of one closed hour, simplified at the map's finest tolerance.

    Written by vehicles.track_hours (the periodic job, or a track query that finds the
    hour missing); `points` is a packed array of (ms into the hour, lat, lon), see there.
    """

    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="track_hours")
    hour = models.DateTimeField(help_text="The hour's start (UTC)")
    samples = models.PositiveIntegerField(help_text="Samples with a position it was built from")
    points = models.BinaryField()
    built_at = models.DateTimeField(default=timezone.now)

    class Meta:
        constraints = [
            models.UniqueConstraint(fields=["vehicle", "hour"], name="track_hour_once"),
        ]

    def __str__(self) -> str:
        return f"{self.vehicle_id}/{self.hour:%Y-%m-%d %H}h"


class CameraFrame(models.Model):
    """The latest roof-camera frame of a vehicle (one row per vehicle)."""

    vehicle = models.OneToOneField(Vehicle, on_delete=models.CASCADE, related_name="camera")
    jpeg = models.BinaryField()
    taken_at = models.DateTimeField()

    def __str__(self) -> str:
        return f"camera of {self.vehicle}"


class EventKind(models.TextChoices):
    OFFLINE = "offline", _("Vehicle offline")
    ONLINE = "online", _("Vehicle back online")
    BATTERY_LOW = "battery_low", _("Battery low")
    LEFT_BOUNDARY = "left_boundary", _("Left the field or farm boundary")
    LEADER_LOST = "leader_lost", _("Follower halted: leader link lost")
    TASK_FAILED = "task_failed", _("Task failed")
    TASK_SUCCEEDED = "task_succeeded", _("Task succeeded")
    CHARGING_STARTED = "charging_started", _("Charging started")
    CHARGING_FINISHED = "charging_finished", _("Charging finished")
    IMPORT_FAILED = "import_failed", _("File import failed")
    STOP = "stop", _("Stop")
    RELEASE = "release", _("Stop lifted")
    UNCOVERED_STRIP = "uncovered_strip", _("Strip left uncovered")
    SAMPLES_SET_ASIDE = "samples_set_aside", _("Samples set aside by the vehicle")


class EventQuerySet(models.QuerySet):
    def for_user(self, user):
        return self.filter(farm__memberships__user=user)

    def unacknowledged(self):
        return self.filter(acknowledged_at__isnull=True)

    def acknowledge_all(self, user) -> list[int]:
        """Mark every open event of these as seen by `user`; the ids it marked.

        One conditional UPDATE: an event a colleague acknowledged a moment ago keeps
        his name and time."""
        open_events = self.unacknowledged()
        ids = list(open_events.values_list("id", flat=True))
        open_events.filter(id__in=ids).update(acknowledged_at=timezone.now(), acknowledged_by=user)
        return ids


class Event(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="events")
    vehicle = models.ForeignKey(
        Vehicle, null=True, blank=True, on_delete=models.CASCADE, related_name="events"
    )
    kind = models.CharField(max_length=32, choices=EventKind.choices)
    message = models.TextField(blank=True, help_text="In English; each reader sees text_key's")
    # The words in every language (vehicles.said): blank for events written before them.
    text_key = models.CharField(max_length=32, blank=True)
    params = models.JSONField(default=dict, blank=True)
    time = models.DateTimeField(default=timezone.now)
    acknowledged_at = models.DateTimeField(null=True, blank=True)
    acknowledged_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.SET_NULL
    )

    objects = EventQuerySet.as_manager()

    class Meta:
        ordering = ["-time"]
        indexes = [models.Index(fields=["farm", "-time"], name="event_recent")]

    def __str__(self) -> str:
        return f"{self.get_kind_display()}: {self.message}"

    def acknowledge(self, user) -> None:
        if self.acknowledged_at is None:
            self.acknowledged_at = timezone.now()
            self.acknowledged_by = user
            self.save(update_fields=["acknowledged_at", "acknowledged_by"])

    def as_message(self) -> dict:
        return {
            "id": self.id,
            "kind": self.kind,
            "vehicle": self.vehicle_id,
            "message": self.message,
            "text_key": self.text_key,
            "params": self.params,
            "time": iso_ms(self.time),
            "acknowledged": self.acknowledged_at is not None,
        }

    def text(self) -> str:
        """The event's words in the active language."""
        return said.render(self.text_key, self.params, self.message)


# Registered with the app here; the rules that use it live in vehicles.rules.
from vehicles.conditions import Condition  # noqa: E402, F401
