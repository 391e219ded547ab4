"""What the farmer API shows of vehicles, keys, telemetry and events."""

from django.utils.translation import gettext as _
from rest_framework import serializers

from fleet.serializers import MemberFarm
from vehicles.models import (
    MAX_IMPLEMENT_WIDTH_M,
    MAX_SPEED_MPS,
    Event,
    TelemetrySample,
    Vehicle,
    VehicleKey,
)


class StopNoteSerializer(serializers.Serializer):
    """The Stop in force: who gave it, when, and how ("Stop" or "Stop all")."""

    by = serializers.CharField()
    at = serializers.CharField(allow_null=True)
    how = serializers.CharField()


class VehicleSerializer(serializers.ModelSerializer):
    farm = MemberFarm()
    commands = serializers.ListField(child=serializers.CharField(), read_only=True)
    online = serializers.SerializerMethodField()
    stop = serializers.BooleanField(source="stop_requested", read_only=True)
    stopped = StopNoteSerializer(source="stop_note", read_only=True, allow_null=True)

    class Meta:
        model = Vehicle
        validators: list = []  # a duplicate name is answered from the database's constraint
        fields = [
            "id",
            "farm",
            "name",
            "kind",
            "model",
            "max_speed_mps",
            "implement_name",
            "implement_width_m",
            "implement_offset_m",
            "battery_capacity_kwh",
            "lat",
            "lon",
            "heading",
            "speed",
            "battery",
            "state",
            "extras",
            "online",
            "stop",
            "stopped",
            "last_seen",
            "commands",
        ]
        read_only_fields = [
            "lat",
            "lon",
            "heading",
            "speed",
            "battery",
            "state",
            "extras",
            "last_seen",
        ]

    def get_online(self, vehicle: Vehicle) -> bool:
        return vehicle.is_online()

    def validate_max_speed_mps(self, value: float) -> float:
        if not 0 < value <= MAX_SPEED_MPS:
            raise serializers.ValidationError(
                _("must be over 0 and at most %(mps)s m/s (%(kmh)s km/h)")
                % {"mps": f"{MAX_SPEED_MPS:g}", "kmh": round(MAX_SPEED_MPS * 3.6)}
            )
        return value

    def validate_implement_width_m(self, value: float) -> float:
        return implement_width(value)

    def validate_implement_offset_m(self, value: float) -> float:
        if not -MAX_IMPLEMENT_WIDTH_M <= value <= MAX_IMPLEMENT_WIDTH_M:
            raise serializers.ValidationError(
                _("must be between -%(max)s and %(max)s m") % {"max": f"{MAX_IMPLEMENT_WIDTH_M:g}"}
            )
        return value

    def validate_battery_capacity_kwh(self, value: float | None) -> float | None:
        if value is not None and not 0 < value <= 10_000:
            raise serializers.ValidationError(
                _("must be over 0 and at most %(max)s kWh") % {"max": 10_000}
            )
        return value


def implement_width(value: float) -> float:
    """A working width the work records can draw: over 0 and at most 60 m."""
    if not 0 < value <= MAX_IMPLEMENT_WIDTH_M:
        raise serializers.ValidationError(
            _("must be over 0 and at most %(max)s m") % {"max": f"{MAX_IMPLEMENT_WIDTH_M:g}"}
        )
    return value


class VehicleKeySerializer(serializers.ModelSerializer):
    revoked = serializers.SerializerMethodField()

    class Meta:
        model = VehicleKey
        fields = ["id", "prefix", "label", "created_at", "revoked_at", "last_used_at", "revoked"]

    def get_revoked(self, key: VehicleKey) -> bool:
        return key.revoked_at is not None


class NewKeySerializer(VehicleKeySerializer):
    key = serializers.CharField(read_only=True, help_text="Shown this once only")

    class Meta(VehicleKeySerializer.Meta):
        fields = [*VehicleKeySerializer.Meta.fields, "key"]


class TrackPointSerializer(serializers.ModelSerializer):
    class Meta:
        model = TelemetrySample
        fields = ["t", "lat", "lon", "heading", "speed", "battery", "state"]


class EventSerializer(serializers.ModelSerializer):
    farm: serializers.SlugRelatedField = serializers.SlugRelatedField(
        slug_field="slug", read_only=True
    )
    vehicle_name = serializers.CharField(
        source="vehicle.name", default=None, read_only=True, allow_null=True
    )
    acknowledged = serializers.SerializerMethodField()
    text = serializers.SerializerMethodField(help_text="The event in the request's language")

    class Meta:
        model = Event
        fields = [
            "id",
            "farm",
            "vehicle",
            "vehicle_name",
            "kind",
            "message",
            "text",
            "text_key",
            "params",
            "time",
            "acknowledged",
            "acknowledged_at",
        ]

    def get_text(self, event: Event) -> str:
        return event.text()

    def get_acknowledged(self, event: Event) -> bool:
        return event.acknowledged_at is not None
