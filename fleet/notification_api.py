"""Farmer API: which kinds of event reach me by e-mail, per farm (any member, for themself)."""

from django.shortcuts import get_object_or_404
from drf_spectacular.utils import extend_schema
from rest_framework import serializers
from rest_framework.decorators import api_view
from rest_framework.response import Response

from fleet.models import Membership
from fleet.notifications import UnknownKind, choose_email_kinds, email_kinds
from vehicles.models import EventKind


class NotificationChoiceSerializer(serializers.Serializer):
    email_kinds = serializers.ListField(
        child=serializers.ChoiceField(EventKind.choices), max_length=len(EventKind.values)
    )
    # Text, not EmailField: a farmer without an address has "", which is no e-mail format.
    email = serializers.CharField(read_only=True, help_text="Where the e-mails go ('' if none)")


@extend_schema(request=NotificationChoiceSerializer, responses={200: NotificationChoiceSerializer})
@api_view(["GET", "PUT"])
def my_notifications(request, slug: str):
    """Read or replace the caller's choice of event kinds e-mailed from this farm."""
    membership = get_object_or_404(Membership, farm__slug=slug, user=request.user)
    if request.method == "PUT":
        choice = NotificationChoiceSerializer(data=request.data)
        choice.is_valid(raise_exception=True)
        try:
            choose_email_kinds(membership, choice.validated_data["email_kinds"])
        except UnknownKind as problem:
            raise serializers.ValidationError({"email_kinds": str(problem)}) from None
    return Response({"email_kinds": email_kinds(membership), "email": request.user.email})
