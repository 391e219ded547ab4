"""What the farmer API shows of a work record."""

from django.urls import reverse
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from tasks.work.models import WorkRecord

EXPORT_FORMATS = ("isoxml", "geojson", "csv")


class WorkRecordSerializer(serializers.ModelSerializer):
    farm: serializers.SlugRelatedField = serializers.SlugRelatedField(
        slug_field="slug", read_only=True
    )
    # DRF takes declared fields off the class, so this never shadows Field.field_name.
    field_name = serializers.CharField(  # type: ignore[assignment]
        source="field.name", read_only=True, allow_null=True
    )
    vehicle_name = serializers.CharField(source="vehicle.name", read_only=True)
    worked_area_ha = serializers.FloatField(read_only=True)
    share_of_field = serializers.FloatField(read_only=True, allow_null=True)
    overlap_ha = serializers.FloatField(read_only=True)
    energy_kwh = serializers.FloatField(read_only=True, allow_null=True)
    average_working_speed_mps = serializers.FloatField(read_only=True, allow_null=True)
    exports = serializers.SerializerMethodField()

    class Meta:
        model = WorkRecord
        fields = [
            "id",
            "kind",
            "farm",
            "task",
            "field",
            "field_name",
            "day",
            "vehicle",
            "vehicle_name",
            "implement",
            "implement_width_m",
            "driver",
            "started_at",
            "ended_at",
            "worked_area_ha",
            "share_of_field",
            "overlap_ha",
            "distance_m",
            "worked_distance_m",
            "working_s",
            "average_working_speed_mps",
            "battery_used_pct",
            "energy_kwh",
            "working_inferred",
            "exports",
        ]
        read_only_fields = fields

    @extend_schema_field(
        {"type": "object", "properties": {f: {"type": "string"} for f in EXPORT_FORMATS}}
    )
    def get_exports(self, record: WorkRecord) -> dict:
        url = reverse("work-export-file", args=[record.id])
        return {f: f"{url}?format={f}" for f in EXPORT_FORMATS}


class SwathFeatureSerializer(serializers.Serializer):
    type = serializers.CharField()
    id = serializers.IntegerField()
    geometry = serializers.DictField()
    properties = serializers.DictField()


class FieldDaySerializer(serializers.Serializer):
    field = serializers.IntegerField()
    day = serializers.DateField()
    covered_ha = serializers.FloatField()
    twice_ha = serializers.FloatField()
    share_covered = serializers.FloatField()
    share_twice = serializers.FloatField()


class SwathsSerializer(serializers.Serializer):
    """New swath pieces as a GeoJSON FeatureCollection, with the field-day totals."""

    type = serializers.CharField()
    features = SwathFeatureSerializer(many=True)
    last = serializers.IntegerField(help_text="Ask again with ?after= this")
    more = serializers.BooleanField(help_text="More pieces are waiting")
    fields = FieldDaySerializer(many=True)  # type: ignore[assignment]  # a declared field, as above
