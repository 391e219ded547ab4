"""What the farmer API shows of farms, fields and places."""

import orjson
from django.utils.translation import gettext as _
from rest_framework import serializers

from fleet.models import Farm, Field, Place
from fleet.permissions import farms_of
from fleet.query import SLUG
from fleet.shapes import metres_outside, polygon_from_geojson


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


# A robot sent to a field drives to its entry point and leaves through its exit: a
# point out in the next field or the yard would take it there. A tap a little off
# the edge is still taken: a finger is wide, and the gate stands beside the headland.
POINT_REACH_M = 20.0
POINT_WORDS = {"entry": "an entry point", "exit": "an exit point"}


def _check_point(attrs: dict, prefix: str) -> None:
    lat, lon = attrs.get(f"{prefix}_lat"), attrs.get(f"{prefix}_lon")
    if (lat is None) != (lon is None):
        raise serializers.ValidationError(
            {f"{prefix}_lat": "give both latitude and longitude, or neither"}
        )
    if lat is not None and not -90 <= lat <= 90:
        raise serializers.ValidationError({f"{prefix}_lat": "latitude must be within -90..90"})
    if lon is not None and not -180 <= lon <= 180:
        raise serializers.ValidationError({f"{prefix}_lon": "longitude must be within -180..180"})


def _check_point_reaches(shape, lat: float, lon: float, prefix: str) -> None:
    outside = metres_outside(shape, lat, lon)
    if outside > POINT_REACH_M:
        raise serializers.ValidationError(
            {
                f"{prefix}_lat": f"{outside:.0f} m outside the field; {POINT_WORDS[prefix]} "
                f"must lie in the field or within {POINT_REACH_M:.0f} m of its edge"
            }
        )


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
        for prefix in ("entry", "exit"):
            _check_point(attrs, prefix)
        self._check_points_reach_the_field(attrs)
        return attrs

    def _check_points_reach_the_field(self, attrs) -> None:
        """The points as they will be stored, against the boundary as it will be: moving
        the corners away from an entry point is refused as moving the point would be."""
        try:
            shape = polygon_from_geojson(self._after(attrs, "boundary"))
        except ValueError:
            return  # an old field's broken boundary: nothing to measure against
        for prefix in ("entry", "exit"):
            if not {"boundary", f"{prefix}_lat", f"{prefix}_lon"} & attrs.keys():
                continue  # neither the point nor the corners change
            lat, lon = self._after(attrs, f"{prefix}_lat"), self._after(attrs, f"{prefix}_lon")
            if lat is not None and lon is not None:
                _check_point_reaches(shape, lat, lon, prefix)

    def _after(self, attrs, name: str):
        return attrs[name] if name in attrs else getattr(self.instance, name, None)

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
