"""Farmer API: vehicles (live state, keys, track, camera) and events."""

from django.http import HttpResponse
from django.utils.dateparse import parse_datetime
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import NotFound, ValidationError
from rest_framework.response import Response

from fleet.api_base import FarmScopedViewSet
from fleet.live import send_to_farm
from fleet.models import CAN_COMMAND, CAN_MANAGE
from fleet.permissions import farms_of, require_manage, require_role
from vehicles import tracks
from vehicles.models import CameraFrame, Event, Vehicle, VehicleKey
from vehicles.serializers import (
    EventSerializer,
    NewKeySerializer,
    TrackPointSerializer,
    VehicleKeySerializer,
    VehicleSerializer,
)


def _time_param(request, name: str):
    value = request.query_params.get(name)
    if value is None:
        return None
    moment = parse_datetime(value.replace(" ", "+"))
    if moment is None or moment.tzinfo is None:
        raise ValidationError({name: f"{value!r} is not an ISO 8601 time with a zone"})
    return moment


class VehicleViewSet(FarmScopedViewSet):
    serializer_class = VehicleSerializer
    model = Vehicle
    create_roles = CAN_MANAGE
    write_roles = CAN_MANAGE
    duplicate_message = "this farm already has a vehicle of that name"

    def get_queryset(self):
        return super().get_queryset().select_related("farm")

    @extend_schema(request=None, responses={200: VehicleKeySerializer(many=True),
                                            201: NewKeySerializer})
    @action(detail=True, methods=["get", "post"])
    def keys(self, request, pk=None):
        """List the vehicle's keys, or create one (its secret is shown this once)."""
        vehicle = self.get_object()
        require_manage(request.user, vehicle.farm_id)
        if request.method == "GET":
            return Response(VehicleKeySerializer(vehicle.keys.all(), many=True).data)
        key, secret = VehicleKey.issue(vehicle, label=str(request.data.get("label", ""))[:100])
        data = NewKeySerializer(key).data | {"key": secret}
        return Response(data, status=status.HTTP_201_CREATED)

    @extend_schema(request=None, responses={200: VehicleKeySerializer})
    @action(detail=True, methods=["post"], url_path=r"keys/(?P<key_id>\d+)/revoke")
    def revoke_key(self, request, pk=None, key_id=None):
        vehicle = self.get_object()
        require_manage(request.user, vehicle.farm_id)
        key = vehicle.keys.filter(pk=key_id).first()
        if key is None:
            raise NotFound("no such key for this vehicle")
        key.revoke()
        return Response(VehicleKeySerializer(key).data)

    @extend_schema(
        parameters=[OpenApiParameter("start", OpenApiTypes.DATETIME),
                    OpenApiParameter("end", OpenApiTypes.DATETIME),
                    OpenApiParameter("max_points", OpenApiTypes.INT)],
        responses={200: TrackPointSerializer(many=True)})
    @action(detail=True, methods=["get"])
    def track(self, request, pk=None):
        """The recorded track in a time range, simplified to at most max_points."""
        vehicle = self.get_object()
        start, end = _time_param(request, "start"), _time_param(request, "end")
        try:
            max_points = int(request.query_params.get("max_points", 5000))
        except ValueError:
            raise ValidationError({"max_points": "must be a whole number"}) from None
        if not 2 <= max_points <= 100_000:
            raise ValidationError({"max_points": "must be between 2 and 100000"})
        return Response(tracks.track(vehicle, start, end, max_points))

    @extend_schema(responses={(200, "image/jpeg"): OpenApiTypes.BINARY})
    @action(detail=True, methods=["get"])
    def camera(self, request, pk=None):
        """The roof camera's latest frame."""
        vehicle = self.get_object()
        frame = CameraFrame.objects.filter(vehicle=vehicle).first()
        if frame is None:
            raise NotFound("no camera frame from this vehicle yet")
        response = HttpResponse(bytes(frame.jpeg), content_type="image/jpeg")
        response["Cache-Control"] = "no-store"
        return response


class EventViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    serializer_class = EventSerializer

    def get_queryset(self):
        events = Event.objects.filter(farm__in=farms_of(self.request.user)).select_related(
            "farm", "vehicle")
        farm = self.request.query_params.get("farm")
        if farm:
            events = events.filter(farm__slug=farm)
        if self.request.query_params.get("open") in {"1", "true"}:
            events = events.unacknowledged()
        return events

    @extend_schema(request=None, responses={200: EventSerializer})
    @action(detail=True, methods=["post"])
    def acknowledge(self, request, pk=None):
        event = self.get_object()
        require_role(request.user, event.farm_id, CAN_COMMAND, "acknowledge events")
        event.acknowledge(request.user)
        send_to_farm(event.farm_id, "event", event.as_message())
        return Response(EventSerializer(event).data)

