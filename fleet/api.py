"""Farmer API: farms, fields and places, scoped to the caller's farms."""

from django.shortcuts import get_object_or_404
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import extend_schema
from rest_framework import viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import ValidationError
from rest_framework.response import Response

from fleet.api_base import FarmScopedViewSet
from fleet.field_checks import field_warnings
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

    @extend_schema(request=OpenApiTypes.OBJECT, responses={200: OpenApiTypes.OBJECT})
    @action(detail=False, methods=["post"])
    def check(self, request):
        """Before saving corners: {"farm", "boundary", optional "field" (the one being
        edited)} -> the area, what lies outside the fence, the fields it overlaps."""
        body = request.data if isinstance(request.data, dict) else {}
        farm = get_object_or_404(farms_of(request.user), slug=str(body.get("farm", "")))
        editing = body.get("field")
        if editing is not None and not isinstance(editing, int):
            raise ValidationError({"field": "must be a field's id"})
        boundary = body.get("boundary")
        if not isinstance(boundary, dict):
            raise ValidationError({"boundary": "must be a GeoJSON polygon"})
        try:
            return Response(field_warnings(farm, boundary, except_field=editing))
        except ValueError as problem:
            raise ValidationError({"boundary": str(problem)}) from None


class PlaceViewSet(FarmScopedViewSet):
    serializer_class = PlaceSerializer
    model = Place
    create_roles = CAN_MANAGE
    write_roles = CAN_MANAGE
