from django.contrib import admin, messages

from vehicles.models import (
    REPORTED,
    CameraFrame,
    Event,
    TelemetrySample,
    TrackHour,
    Vehicle,
    VehicleKey,
)


class KeyInline(admin.TabularInline):
    model = VehicleKey
    extra = 0
    fields = readonly_fields = ("prefix", "label", "created_at", "last_used_at", "revoked_at")
    can_delete = False

    def has_add_permission(self, request, obj=None) -> bool:
        return False  # keys are made with the "Create a key" action, which shows it once


@admin.register(Vehicle)
class VehicleAdmin(admin.ModelAdmin):
    list_display = [
        "name",
        "kind",
        "farm",
        "implement_width_m",
        "state",
        "battery",
        "online",
        "last_seen",
        "stop_requested",
    ]
    list_filter = ["kind", "farm", "online", "state"]
    search_fields = ["name", "model"]
    readonly_fields = [*REPORTED, "revision"]  # set by its reports; the revision by commands
    inlines = [KeyInline]
    actions = ["create_key"]

    @admin.action(description="Create a key (shown once)")
    def create_key(self, request, queryset):
        for vehicle in queryset:
            _, secret = VehicleKey.issue(vehicle, label=f"admin: {request.user}")
            self.message_user(
                request,
                f"New key for {vehicle}: {secret} — copy it now, it is not shown again.",
                messages.WARNING,
            )


@admin.register(VehicleKey)
class VehicleKeyAdmin(admin.ModelAdmin):
    list_display = ["prefix", "vehicle", "label", "created_at", "last_used_at", "revoked_at"]
    list_filter = ["vehicle__farm"]
    readonly_fields = ["prefix", "hashed", "vehicle", "created_at", "last_used_at"]
    actions = ["revoke"]

    def has_add_permission(self, request) -> bool:
        return False

    @admin.action(description="Revoke the selected keys")
    def revoke(self, request, queryset):
        for key in queryset:
            key.revoke()


@admin.register(TelemetrySample)
class TelemetryAdmin(admin.ModelAdmin):
    """Telemetry is a record of what happened: read-only."""

    list_display = ["vehicle", "t", "lat", "lon", "heading", "speed", "battery", "state"]
    list_filter = ["vehicle__farm", "vehicle", "state"]
    date_hierarchy = "t"
    show_full_result_count = False

    def has_add_permission(self, request) -> bool:
        return False

    def has_change_permission(self, request, obj=None) -> bool:
        return False


@admin.register(TrackHour)
class TrackHourAdmin(admin.ModelAdmin):
    """The hourly track pieces are derived from telemetry (vehicles.track_hours): read-only."""

    list_display = ["vehicle", "hour", "samples", "built_at"]
    list_filter = ["vehicle__farm", "vehicle"]
    date_hierarchy = "hour"
    exclude = ["points"]
    show_full_result_count = False

    def has_add_permission(self, request) -> bool:
        return False

    def has_change_permission(self, request, obj=None) -> bool:
        return False


@admin.register(CameraFrame)
class CameraFrameAdmin(admin.ModelAdmin):
    list_display = ["vehicle", "taken_at"]
    readonly_fields = ["vehicle", "taken_at"]
    exclude = ["jpeg"]


@admin.register(Event)
class EventAdmin(admin.ModelAdmin):
    list_display = ["time", "kind", "farm", "vehicle", "message", "acknowledged_at"]
    list_filter = ["kind", "farm", ("acknowledged_at", admin.EmptyFieldListFilter)]
    search_fields = ["message", "vehicle__name"]
    date_hierarchy = "time"
