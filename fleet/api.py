"""Farmer API: farms, fields and places, scoped to the caller's farms."""

from rest_framework import viewsets

from fleet.api_base import FarmScopedViewSet
from fleet.models import CAN_MANAGE, Field, Place
from fleet.permissions import farms_of
from fleet.serializers import FarmSerializer, FieldSerializer, PlaceSerializer


class FarmViewSet(viewsets.ReadOnlyModelViewSet):
    serializer_class = FarmSerializer
    lookup_field = "slug"

    def get_queryset(self):
        return farms_of(self.request.user).order_by("name")


class FieldViewSet(FarmScopedViewSet):
    serializer_class = FieldSerializer
    model = Field


class PlaceViewSet(FarmScopedViewSet):
    serializer_class = PlaceSerializer
    model = Place
    create_roles = CAN_MANAGE
    write_roles = CAN_MANAGE
