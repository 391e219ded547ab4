"""The farm's own records: Farm, Membership, Field and Place.

This is the ground floor: nothing here imports vehicles or tasks.
"""

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.db.models import Q
from django.utils.translation import gettext_lazy as _

from fleet import geo
from fleet.shapes import geodesic_area_m2, polygon_from_geojson

LAT_RANGE = Q(lat__gte=-90) & Q(lat__lte=90)
LON_RANGE = Q(lon__gte=-180) & Q(lon__lte=180)


class Farm(models.Model):
    name = models.CharField(max_length=100)
    slug = models.SlugField(max_length=50, unique=True)
    lat = models.FloatField(help_text="Latitude of the farm yard, WGS84 degrees")
    lon = models.FloatField(help_text="Longitude of the farm yard, WGS84 degrees")
    utm_epsg = models.PositiveIntegerField(editable=False, help_text="Derived from the location")
    boundary = models.JSONField(
        null=True, blank=True, help_text="The farm's fence as a GeoJSON Polygon (lon, lat)"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name"]
        constraints = [
            models.CheckConstraint(condition=LAT_RANGE & LON_RANGE, name="farm_location_in_range"),
        ]

    def __str__(self) -> str:
        return self.name

    def save(self, *args, **kwargs):
        # The zone follows the location (pyproj, with Norway's zone-32 exception).
        self.utm_epsg = geo.utm_epsg(self.lat, self.lon)
        super().save(*args, **kwargs)

    @property
    def utm_zone(self) -> int:
        return self.utm_epsg % 100

    def frame(self) -> geo.UtmFrame:
        return geo.UtmFrame(self.utm_epsg)

    def boundary_ring(self) -> list[list[float]] | None:
        """The fence as [[lat, lon], ...] for the vehicles (they speak lat/lon)."""
        if not self.boundary:
            return None
        return [[lat, lon] for lon, lat in self.boundary["coordinates"][0]]

    def role_of(self, user) -> str | None:
        if not user.is_authenticated:
            return None
        membership = self.memberships.filter(user=user).only("role").first()
        return membership.role if membership else None


class Role(models.TextChoices):
    OWNER = "owner", _("Owner")
    OPERATOR = "operator", _("Operator")
    VIEWER = "viewer", _("Viewer")


# Who may do what: viewers read, operators also command, owners also manage.
CAN_COMMAND = {Role.OWNER, Role.OPERATOR}
CAN_MANAGE = {Role.OWNER}


class Membership(models.Model):
    user = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="memberships"
    )
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="memberships")
    role = models.CharField(max_length=10, choices=Role.choices, default=Role.VIEWER)

    class Meta:
        constraints = [
            models.UniqueConstraint(fields=["user", "farm"], name="one_membership_per_farm"),
            models.CheckConstraint(condition=Q(role__in=Role.values), name="membership_role_known"),
        ]

    def __str__(self) -> str:
        return f"{self.user} ({self.role}) at {self.farm}"


class Field(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="fields")
    name = models.CharField(max_length=100)
    boundary = models.JSONField(help_text="GeoJSON Polygon or MultiPolygon (lon, lat), holes kept")
    area_ha = models.FloatField(default=0.0, editable=False)
    headland_m = models.FloatField(default=12.0)
    entry_lat = models.FloatField(null=True, blank=True)
    entry_lon = models.FloatField(null=True, blank=True)
    exit_lat = models.FloatField(null=True, blank=True)
    exit_lon = models.FloatField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name"]
        constraints = [
            models.UniqueConstraint(fields=["farm", "name"], name="field_name_unique_per_farm"),
            models.CheckConstraint(condition=Q(headland_m__gte=0), name="field_headland_positive"),
        ]

    def __str__(self) -> str:
        return self.name

    def clean(self) -> None:
        try:
            shape = polygon_from_geojson(self.boundary)
        except ValueError as problem:
            raise ValidationError({"boundary": str(problem)}) from None
        self.area_ha = area_ha(shape)

    def entry(self) -> tuple[float, float] | None:
        if self.entry_lat is None or self.entry_lon is None:
            return None
        return self.entry_lat, self.entry_lon

    def exit(self) -> tuple[float, float] | None:
        if self.exit_lat is None or self.exit_lon is None:
            return None
        return self.exit_lat, self.exit_lon

    def centre(self) -> tuple[float, float]:
        point = polygon_from_geojson(self.boundary).representative_point()
        return point.y, point.x


def area_ha(shape) -> float:
    """Area in hectares on the ellipsoid, wherever the field lies (not in the farm's zone)."""
    return geodesic_area_m2(shape) / 10_000.0


class PlaceKind(models.TextChoices):
    CHARGING_STATION = "charging_station", _("Charging station")
    PARKING = "parking", _("Parking")
    FIELD_EXIT = "field_exit", _("Field exit")
    DEPOT = "depot", _("Depot")


class Place(models.Model):
    farm = models.ForeignKey(Farm, on_delete=models.CASCADE, related_name="places")
    name = models.CharField(max_length=100)
    kind = models.CharField(max_length=20, choices=PlaceKind.choices)
    lat = models.FloatField()
    lon = models.FloatField()
    radius_m = models.FloatField(default=5.0)

    class Meta:
        ordering = ["kind", "name"]
        constraints = [
            models.UniqueConstraint(fields=["farm", "name"], name="place_name_unique_per_farm"),
            models.CheckConstraint(condition=LAT_RANGE & LON_RANGE, name="place_in_range"),
            models.CheckConstraint(condition=Q(radius_m__gt=0), name="place_radius_positive"),
            models.CheckConstraint(condition=Q(kind__in=PlaceKind.values), name="place_kind_known"),
        ]

    def __str__(self) -> str:
        return f"{self.name} ({self.get_kind_display()})"


class NotificationPreference(models.Model):
    """One kind of event that reaches one member of a farm by e-mail.

    `event_kind` names a vehicles.models.EventKind; it is a plain string here so the
    ground floor does not import vehicles (fleet.notifications checks the names).
    """

    membership = models.ForeignKey(
        Membership, on_delete=models.CASCADE, related_name="notification_preferences"
    )
    event_kind = models.CharField(max_length=32)
    by_email = models.BooleanField(default=True)

    class Meta:
        ordering = ["membership", "event_kind"]
        constraints = [
            models.UniqueConstraint(
                fields=["membership", "event_kind"], name="one_preference_per_kind"
            ),
        ]

    def __str__(self) -> str:
        return f"{self.membership}: {self.event_kind}"
