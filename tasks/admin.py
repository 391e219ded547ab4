from django.contrib import admin

from tasks.models import Route, Task, TaskEvent
from tasks.work.models import WorkRecord


@admin.register(Route)
class RouteAdmin(admin.ModelAdmin):
    list_display = [
        "name",
        "farm",
        "purpose",
        "waypoint_count",
        "length_m",
        "source_format",
        "created_at",
    ]
    list_filter = ["farm", "purpose", "source_format"]
    search_fields = ["name", "source_name"]
    readonly_fields = ["length_m", "created_at"]


class TaskEventInline(admin.TabularInline):
    model = TaskEvent
    extra = 0
    fields = readonly_fields = ("at", "from_state", "to_state", "by", "reason")
    can_delete = False

    def has_add_permission(self, request, obj=None) -> bool:
        return False


@admin.register(Task)
class TaskAdmin(admin.ModelAdmin):
    """Tasks change only through dispatch, so the admin shows them read-only."""

    list_display = [
        "id",
        "vehicle",
        "kind",
        "state",
        "progress",
        "revision",
        "created_by",
        "created_at",
        "finished_at",
    ]
    list_filter = ["state", "kind", "vehicle__farm"]
    search_fields = ["vehicle__name", "message"]
    inlines = [TaskEventInline]

    def has_add_permission(self, request) -> bool:
        return False

    def has_change_permission(self, request, obj=None) -> bool:
        return False


@admin.register(WorkRecord)
class WorkRecordAdmin(admin.ModelAdmin):
    """The work log, read-only: the records are the tracker's (tasks.work.tracker)."""

    list_display = [
        "day",
        "field",
        "vehicle",
        "kind",
        "task",
        "worked_area_ha",
        "overlap_ha",
        "distance_m",
        "battery_used_pct",
        "working_inferred",
    ]
    list_filter = ["kind", "day", "farm", "field", "vehicle"]
    date_hierarchy = "day"

    def has_add_permission(self, request) -> bool:
        return False

    def has_change_permission(self, request, obj=None) -> bool:
        return False
