"""Work records: what each machine did on each field, per day and per task.

Registered with the tasks app (tasks/models.py imports this module). Written only by
tasks.work.tracker, from the stored telemetry; read by the work log, the API and the
exports.
"""

from django.db import models
from django.db.models import Q
from django.utils.translation import gettext_lazy as _

from fleet.models import Farm, Field
from vehicles.models import Vehicle


class RecordKind(models.TextChoices):
    DAY = "day", _("Field and day")
    TASK = "task", _("Task")


class WorkRecordQuerySet(models.QuerySet):
    def for_user(self, user):
        return self.filter(farm__memberships__user=user)


class WorkRecord(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="work_records")
    kind = models.CharField(max_length=8, choices=RecordKind.choices)
    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="work_records")
    field = models.ForeignKey(
        Field, null=True, blank=True, on_delete=models.SET_NULL, related_name="work_records"
    )
    task = models.ForeignKey(
        "tasks.Task", null=True, blank=True, on_delete=models.SET_NULL, related_name="work"
    )
    day = models.DateField(help_text="The day (UTC) the work began")
    implement = models.CharField(max_length=100, blank=True)
    implement_width_m = models.FloatField()
    driver = models.CharField(max_length=150, blank=True, help_text='A name, or "autonomous"')
    started_at = models.DateTimeField()
    ended_at = models.DateTimeField()
    distance_m = models.FloatField(default=0.0)
    worked_distance_m = models.FloatField(default=0.0)
    working_s = models.FloatField(default=0.0, help_text="Seconds with the implement working")
    worked_m2 = models.FloatField(default=0.0, help_text="Area the implement went over")
    overlap_m2 = models.FloatField(default=0.0, help_text="Of it, area covered before that day")
    battery_used_pct = models.FloatField(default=0.0)
    working_inferred = models.BooleanField(
        default=False, help_text="The vehicle did not say when it worked: inferred"
    )
    updated_at = models.DateTimeField(auto_now=True)

    objects = WorkRecordQuerySet.as_manager()

    class Meta:
        ordering = ["-day", "-started_at", "id"]
        constraints = [
            models.CheckConstraint(condition=Q(kind__in=RecordKind.values), name="work_kind_known"),
            models.UniqueConstraint(
                fields=["vehicle", "field", "day"],
                condition=Q(kind="day"),
                name="work_day_once",
            ),
            models.UniqueConstraint(
                fields=["vehicle", "task"], condition=Q(kind="task"), name="work_task_once"
            ),
        ]
        indexes = [models.Index(fields=["farm", "-day"], name="work_recent")]

    def __str__(self) -> str:
        return f"{self.vehicle} on {self.field or '-'} {self.day}"

    @property
    def worked_area_ha(self) -> float:
        return self.worked_m2 / 10_000.0

    @property
    def overlap_ha(self) -> float:
        return self.overlap_m2 / 10_000.0

    @property
    def share_of_field(self) -> float | None:
        """The part of the field this record covered (overlap counted once), 0..1."""
        if self.field is None or not self.field.area_ha:
            return None
        covered_ha = max(self.worked_area_ha - self.overlap_ha, 0.0)
        return min(covered_ha / self.field.area_ha, 1.0)

    @property
    def average_working_speed_mps(self) -> float | None:
        return self.worked_distance_m / self.working_s if self.working_s > 0 else None

    @property
    def energy_kwh(self) -> float | None:
        capacity = self.vehicle.battery_capacity_kwh
        return None if capacity is None else self.battery_used_pct / 100.0 * capacity

    def swaths(self):
        """The swath pieces this record drew."""
        pieces = WorkSwath.objects.filter(vehicle_id=self.vehicle_id)
        if self.kind == RecordKind.TASK and self.task_id is not None:
            return pieces.filter(task_id=self.task_id)
        if self.field_id is None:
            return pieces.none()
        return pieces.filter(field_id=self.field_id, day=self.day)


class WorkArea(models.Model):
    """The pass-count raster of one field on one day (tasks.work.raster), all machines."""

    field = models.ForeignKey(Field, on_delete=models.CASCADE, related_name="work_areas")
    day = models.DateField()
    raster = models.BinaryField()
    covered_m2 = models.FloatField(default=0.0)
    twice_m2 = models.FloatField(default=0.0)
    version = models.PositiveIntegerField(default=0)
    updated_at = models.DateTimeField(auto_now=True)

    class Meta:
        constraints = [models.UniqueConstraint(fields=["field", "day"], name="work_area_once")]

    def __str__(self) -> str:
        return f"{self.field} {self.day}"


class WorkSwath(models.Model):
    """A piece of worked swath as the map draws it (one per vehicle, field and update)."""

    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="+")
    vehicle = models.ForeignKey(Vehicle, on_delete=models.CASCADE, related_name="+")
    field = models.ForeignKey(Field, on_delete=models.CASCADE, related_name="+")
    task = models.ForeignKey(
        "tasks.Task", null=True, blank=True, on_delete=models.SET_NULL, related_name="+"
    )
    day = models.DateField()
    polygon = models.JSONField(help_text="GeoJSON (Multi)Polygon, lon/lat")
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        indexes = [models.Index(fields=["farm", "id"], name="work_swath_new")]

    def __str__(self) -> str:
        return f"swath {self.id} of {self.vehicle_id}"


class WorkCursor(models.Model):
    """How far the tracker has read one vehicle's samples, and the pass it is in."""

    vehicle = models.OneToOneField(Vehicle, on_delete=models.CASCADE, related_name="+")
    last_t = models.DateTimeField()
    last_sample = models.JSONField(help_text="The last sample read: t, lat, lon, ...")
    pass_id = models.BigIntegerField(default=0)
    pass_s_m = models.FloatField(default=0.0)

    def __str__(self) -> str:
        return f"work cursor of {self.vehicle_id}"
