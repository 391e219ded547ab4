"""Farmer API: vehicles (live state, keys, track, camera) and events."""

from django.http import HttpResponse
from django.shortcuts import get_object_or_404
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, extend_schema, extend_schema_view
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action, api_view
from rest_framework.exceptions import NotFound, ValidationError
from rest_framework.renderers import BaseRenderer, JSONRenderer
from rest_framework.response import Response
from rest_framework.settings import api_settings

from fleet.api_base import FarmScopedViewSet, FormatNamed
from fleet.live import send_to_farm
from fleet.models import CAN_COMMAND, CAN_MANAGE
from fleet.permissions import farms_of, require_manage, require_role
from fleet.query import farm_param, filter_parameters, flag_param, time_param
from vehicles import tracks
from vehicles.models import CameraFrame, Event, Vehicle, VehicleKey
from vehicles.serializers import (
    EventSerializer,
    NewKeySerializer,
    TrackPointSerializer,
    VehicleKeySerializer,
    VehicleSerializer,
)
from vehicles.track_download import GPX_MEDIA_TYPE, gpx_download


class GPXRenderer(BaseRenderer):
    """The track as GPX (`track.gpx`, `track/?format=gpx`): the view streams the file
    itself, and its errors are answered in JSON like the rest of the API."""

    media_type = GPX_MEDIA_TYPE
    format = "gpx"

    def render(self, data, accepted_media_type=None, renderer_context=None):
        return JSONRenderer().render(data)


class VehicleViewSet(FarmScopedViewSet):
    serializer_class = VehicleSerializer
    model = Vehicle
    create_roles = CAN_MANAGE
    write_roles = CAN_MANAGE
    duplicate_message = "this farm already has a vehicle of that name"

    def get_queryset(self):
        return super().get_queryset().select_related("farm")

    @extend_schema(
        request=None, responses={200: VehicleKeySerializer(many=True), 201: NewKeySerializer}
    )
    @action(detail=True, methods=["get", "post"], pagination_class=None)  # a vehicle has a few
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
        parameters=[
            OpenApiParameter("start", OpenApiTypes.DATETIME),
            OpenApiParameter("end", OpenApiTypes.DATETIME),
            OpenApiParameter(
                "max_points",
                OpenApiTypes.INT,
                description="2 to 100000, default 5000 (not for GPX)",
            ),
            OpenApiParameter(
                "format",
                OpenApiTypes.STR,
                enum=["json", "gpx"],
                description="gpx: every recorded position with its "
                "speed, as a GPX 1.0 file (also at track.gpx)",
            ),
        ],
        responses={
            (200, "application/json"): TrackPointSerializer(many=True),
            (200, "application/gpx+xml"): OpenApiTypes.BINARY,
        },
    )
    @action(
        detail=True,
        methods=["get"],
        pagination_class=None,  # a plain list, as always
        renderer_classes=[*api_settings.DEFAULT_RENDERER_CLASSES, GPXRenderer],
        content_negotiation_class=FormatNamed,
    )
    def track(self, request, pk=None, **kwargs):
        """The recorded track in a time range, simplified to at most max_points; as GPX
        every recorded position, streamed."""
        vehicle = self.get_object()
        start, end = time_param(request, "start"), time_param(request, "end")
        if start is not None and end is not None and end < start:
            raise ValidationError({"end": "must not be before start"})
        try:
            max_points = int(request.query_params.get("max_points", 5000))
        except ValueError:
            raise ValidationError({"max_points": "must be a whole number"}) from None
        if not 2 <= max_points <= 100_000:
            raise ValidationError({"max_points": "must be between 2 and 100000"})
        if isinstance(request.accepted_renderer, GPXRenderer):
            return gpx_download(request, vehicle, start, end)
        return Response(tracks.track(vehicle, start, end, max_points))

    def finalize_response(self, request, response, *args, **kwargs):
        # An error of the GPX export (400, 404) is JSON, as everywhere in the API.
        if isinstance(response, Response) and isinstance(
            getattr(request, "accepted_renderer", None), GPXRenderer
        ):
            request.accepted_renderer = JSONRenderer()
            request.accepted_media_type = JSONRenderer.media_type
        return super().finalize_response(request, response, *args, **kwargs)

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


@extend_schema_view(list=extend_schema(parameters=filter_parameters(farm="slug", open="flag")))
class EventViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    serializer_class = EventSerializer

    def get_queryset(self):
        events = Event.objects.filter(farm__in=farms_of(self.request.user)).select_related(
            "farm", "vehicle"
        )
        farm = farm_param(self.request)
        if farm:
            events = events.filter(farm__slug=farm)
        if flag_param(self.request, "open"):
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


@extend_schema(request=None, responses={200: OpenApiTypes.OBJECT})
@api_view(["POST"])
def acknowledge_all(request, slug: str):
    """Acknowledge every open event of the farm in one go: {"acknowledged_ids": [...]}."""
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    require_role(request.user, farm.pk, CAN_COMMAND, "acknowledge events")
    ids = Event.objects.filter(farm=farm).acknowledge_all(request.user)
    for event in Event.objects.filter(id__in=ids).select_related("vehicle"):
        send_to_farm(farm.pk, "event", event.as_message())
    return Response({"acknowledged_ids": ids})
