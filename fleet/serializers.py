"""What the farmer API shows of farms, fields and places."""

from rest_framework import serializers

from fleet.models import Farm, Field, Place
from fleet.shapes import polygon_from_geojson


class FarmSerializer(serializers.ModelSerializer):
    role = serializers.SerializerMethodField()
    utm_zone = serializers.IntegerField(read_only=True)

    class Meta:
        model = Farm
        fields = ["id", "name", "slug", "lat", "lon", "utm_zone", "boundary", "role"]

    def get_role(self, farm: Farm) -> str | None:
        return farm.role_of(self.context["request"].user)


def _check_point(attrs: dict, prefix: str) -> None:
    lat, lon = attrs.get(f"{prefix}_lat"), attrs.get(f"{prefix}_lon")
    if (lat is None) != (lon is None):
        raise serializers.ValidationError({f"{prefix}_lat": "give both latitude and longitude"})
    if lat is not None and not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise serializers.ValidationError({f"{prefix}_lat": "outside -90..90 / -180..180"})


class FieldSerializer(serializers.ModelSerializer):
    farm = serializers.SlugRelatedField(slug_field="slug", queryset=Farm.objects.all())

    class Meta:
        model = Field
        validators: list = []  # a duplicate name is answered from the database's constraint
        fields = [
            "id",
            "farm",
            "name",
            "boundary",
            "area_ha",
            "headland_m",
            "entry_lat",
            "entry_lon",
            "exit_lat",
            "exit_lon",
        ]
        read_only_fields = ["area_ha"]

    def validate_boundary(self, value):
        try:
            polygon_from_geojson(value)
        except ValueError as problem:
            raise serializers.ValidationError(str(problem)) from None
        return value

    def validate(self, attrs):
        _check_point(attrs, "entry")
        _check_point(attrs, "exit")
        return attrs

    def save(self, **kwargs):
        field = Field(**{**self.validated_data, **kwargs}) if self.instance is None else None
        if field is None:
            for name, value in self.validated_data.items():
                setattr(self.instance, name, value)
            field = self.instance
        field.clean()
        field.save()
        self.instance = field
        return field


class PlaceSerializer(serializers.ModelSerializer):
    farm = serializers.SlugRelatedField(slug_field="slug", queryset=Farm.objects.all())

    class Meta:
        model = Place
        validators: list = []  # a duplicate name is answered from the database's constraint
        fields = ["id", "farm", "name", "kind", "lat", "lon", "radius_m"]

    def validate(self, attrs):
        lat, lon = attrs.get("lat", 0), attrs.get("lon", 0)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise serializers.ValidationError({"lat": "outside -90..90 / -180..180"})
        return attrs
