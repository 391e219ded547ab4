"""The farmer API's base for records that belong to one farm."""

from django.db import IntegrityError, transaction
from django.db.models import CheckConstraint, Model
from django.http import Http404
from rest_framework import serializers, viewsets
from rest_framework.exceptions import ValidationError
from rest_framework.negotiation import DefaultContentNegotiation
from rest_framework.permissions import IsAuthenticated

from fleet.models import CAN_COMMAND
from fleet.permissions import FarmRole, farms_of, require_role
from fleet.query import farm_param


class FarmScopedViewSet(viewsets.ModelViewSet):
    """List, read, create, change and delete things that belong to one of the caller's farms."""

    permission_classes = [IsAuthenticated, FarmRole]
    create_roles = CAN_COMMAND
    write_roles = CAN_COMMAND
    model: type[Model]  # the records' model, set by each viewset
    duplicate_message = "this farm already has one with that name"

    def get_queryset(self):
        objects = self.model._default_manager.filter(farm__in=farms_of(self.request.user))
        farm = farm_param(self.request)
        return objects.filter(farm__slug=farm) if farm else objects

    @staticmethod
    def farm_id_of(obj) -> int:
        return obj.farm_id

    def perform_create(self, serializer):
        farm = serializer.validated_data["farm"]
        if not farms_of(self.request.user).filter(pk=farm.pk).exists():
            raise serializers.ValidationError({"farm": "no such farm"})
        require_role(self.request.user, farm.pk, self.create_roles, "add this")
        self._save(serializer)

    def perform_update(self, serializer):
        if (
            "farm" in serializer.validated_data
            and serializer.validated_data["farm"] != serializer.instance.farm
        ):
            raise serializers.ValidationError({"farm": "cannot be moved to another farm"})
        self._save(serializer)

    def _save(self, serializer):
        try:
            with transaction.atomic():  # a savepoint, so the duplicate leaves nothing behind
                serializer.save()
        except IntegrityError as refused:
            field = checked_field(self.model, refused)
            if field is not None:  # a check the serializer did not make first
                raise serializers.ValidationError({field: "is out of range"}) from None
            raise serializers.ValidationError({"name": self.duplicate_message}) from None


def checked_field(model, refused: IntegrityError) -> str | None:
    """The field of the model's check constraint the database named, if it was one
    (both SQLite and PostgreSQL name a check constraint; a unique one is the name)."""
    for constraint in model._meta.constraints:
        if isinstance(constraint, CheckConstraint) and constraint.name in str(refused):
            return _first_field(constraint.condition)
    return None


def _first_field(condition) -> str:
    child = condition.children[0]
    return child[0].split("__")[0] if isinstance(child, tuple) else _first_field(child)


class FormatNamed(DefaultContentNegotiation):
    """An unknown `?format=` or `track.xyz` is a 400 that names it, not DRF's bare 404."""

    def select_renderer(self, request, renderers, format_suffix=None):
        try:
            return super().select_renderer(request, renderers, format_suffix)
        except Http404:
            known = ", ".join(r.format for r in renderers if r.format != "api")
            raise ValidationError({"format": f"must be one of {known}"}) from None
