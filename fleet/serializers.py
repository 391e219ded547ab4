"""What the farmer API shows of farms, fields and places."""

import orjson
from django.utils.translation import gettext as _
from rest_framework import serializers

from fleet.models import Farm, Field, Place
from fleet.permissions import farms_of
from fleet.query import SLUG
from fleet.shapes import polygon_from_geojson


class MemberFarm(serializers.SlugRelatedField):
    """A farm by slug, looked up among the caller's farms only: to an outsider another
    farm's slug and one that exists nowhere are the same "no such farm"."""

    default_error_messages = {"does_not_exist": "no such farm", "invalid": "no such farm"}

    def __init__(self, **kwargs) -> None:
        super().__init__(slug_field="slug", queryset=Farm.objects.all(), **kwargs)

    def get_queryset(self):
        request = self.context.get("request")
        return farms_of(request.user) if request is not None else Farm.objects.none()

    def to_internal_value(self, data):
        # Checked before the lookup: PostgreSQL refuses a NUL in the query itself.
        if not isinstance(data, str) or not SLUG.match(data):
            self.fail("does_not_exist", slug_name=self.slug_field, value=data)
        return super().to_internal_value(data)


def storable_json(value):
    """A JSON value as the database can keep it: no NUL in any text (PostgreSQL's jsonb
    refuses one), numbers within 64 bits; DRF's parser has already refused NaN and Infinity."""
    try:
        text = orjson.dumps(value)
    except orjson.JSONEncodeError as problem:  # an integer past 64 bits, a key not text
        raise serializers.ValidationError(
            _("cannot be stored: %(problem)s") % {"problem": problem}
        ) from problem
    if b"\\u0000" in text:
        raise serializers.ValidationError(_("must not contain a NUL character"))
    return value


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
    if lat is not None and lon is not None and not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise serializers.ValidationError({f"{prefix}_lat": "outside -90..90 / -180..180"})


class FieldSerializer(serializers.ModelSerializer):
    farm = MemberFarm()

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
        # The database's check, said first and by name (fleet.models.Field).
        extra_kwargs = {"headland_m": {"min_value": 0}}

    def validate_boundary(self, value):
        storable_json(value)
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
        if self.instance is None:
            field = Field(**{**self.validated_data, **kwargs})
        else:
            field = self.instance
            for name, value in self.validated_data.items():
                setattr(field, name, value)
        field.clean()
        field.save()
        self.instance = field
        return field


class PlaceSerializer(serializers.ModelSerializer):
    farm = MemberFarm()

    class Meta:
        model = Place
        validators: list = []  # a duplicate name is answered from the database's constraint
        fields = ["id", "farm", "name", "kind", "lat", "lon", "radius_m"]

    def validate_radius_m(self, value: float) -> float:
        if not value > 0:
            raise serializers.ValidationError(_("must be more than 0 m"))
        return value

    def validate(self, attrs):
        lat, lon = attrs.get("lat", 0), attrs.get("lon", 0)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise serializers.ValidationError({"lat": "outside -90..90 / -180..180"})
        return attrs
