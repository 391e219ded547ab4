"""Farmer API for files: upload routes and fields (with a preview), export, coverage.

Members read and export; operators and owners upload and plan. Another
farm's routes, fields and vehicles are a 404. A refused file or bad input
is a 400 `{"error": ..., "where": ...}` naming the place, never a 500.
"""

from django.http import HttpResponse
from django.shortcuts import get_object_or_404
from django.utils.text import slugify
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, extend_schema
from rest_framework import serializers, status
from rest_framework.negotiation import DefaultContentNegotiation
from rest_framework.parsers import FormParser, MultiPartParser
from rest_framework.response import Response
from rest_framework.views import APIView

from fleet.models import CAN_COMMAND, Field
from fleet.permissions import farms_of, require_role
from fleet.query import moment
from fleet.serializers import FieldSerializer
from tasks import coverage_bounds, imports
from tasks.formats import EXPORT_FORMATS, FileProblem, write_route
from tasks.models import Purpose, Route
from tasks.serializers import RouteSerializer
from vehicles.api import gpx_download
from vehicles.models import TelemetrySample, Vehicle


class ProblemSerializer(serializers.Serializer):
    error = serializers.CharField()
    # Not always there: a body that is not even JSON is refused before any view runs.
    where = serializers.CharField(
        required=False, help_text="the row, line, feature or input at fault, or ''"
    )


class RouteUploadSerializer(serializers.Serializer):
    file = serializers.FileField()
    name = serializers.CharField(required=False, max_length=100)
    purpose = serializers.ChoiceField(choices=Purpose.choices, default=Purpose.WORK)
    field = serializers.IntegerField(required=False, help_text="the field it leads to or works")
    preview = serializers.BooleanField(default=False, help_text="parse only, save nothing")


class FieldUploadSerializer(serializers.Serializer):
    file = serializers.FileField()
    name = serializers.CharField(required=False, max_length=100)
    headland_m = serializers.FloatField(required=False, min_value=0, max_value=200)
    preview = serializers.BooleanField(default=False, help_text="parse only, save nothing")


class RouteParsedSerializer(serializers.Serializer):
    route = RouteSerializer(allow_null=True, help_text="null for a preview")
    points = serializers.ListField(child=serializers.ListField(child=serializers.FloatField()))
    waypoints = serializers.IntegerField()
    length_m = serializers.FloatField()
    format = serializers.CharField()
    warnings = serializers.ListField(child=serializers.CharField())


class FieldParsedSerializer(serializers.Serializer):
    field = FieldSerializer(allow_null=True, help_text="null for a preview")
    boundary = serializers.JSONField(help_text="GeoJSON Polygon or MultiPolygon (lon, lat)")
    area_ha = serializers.FloatField()
    format = serializers.CharField()
    warnings = serializers.ListField(child=serializers.CharField())


class CoverageSerializer(serializers.Serializer):
    working_width_m = serializers.FloatField(min_value=0.5, max_value=100)
    min_turn_radius_m = serializers.FloatField(default=0.0, min_value=0, max_value=100)
    headland_m = serializers.FloatField(
        required=False, min_value=0, max_value=200, help_text="default: the field's own"
    )
    angle_deg = serializers.FloatField(
        required=False,
        allow_null=True,
        min_value=0,
        max_value=180,
        help_text="swath bearing; default: the angle with the fewest turns",
    )
    followers = serializers.IntegerField(default=0, min_value=0, max_value=10)
    name = serializers.CharField(required=False, max_length=100)
    preview = serializers.BooleanField(default=False)


class CoveragePlanSerializer(serializers.Serializer):
    route = RouteSerializer(allow_null=True)
    points = serializers.ListField(child=serializers.ListField(child=serializers.FloatField()))
    coverage_pct = serializers.FloatField()
    length_m = serializers.FloatField()
    swath_count = serializers.IntegerField()
    angle_deg = serializers.FloatField()
    formation_width_m = serializers.FloatField()
    inner_area_ha = serializers.FloatField()
    warnings = serializers.ListField(child=serializers.CharField())


def problem(message: str, where: str = "") -> Response:
    return Response({"error": message, "where": where}, status=status.HTTP_400_BAD_REQUEST)


def checked(serializer: serializers.Serializer) -> dict:
    """The serializer's data, or a FileProblem naming the first input at fault."""
    if not serializer.is_valid():
        name, messages = next(iter(serializer.errors.items()))
        message = messages[0] if isinstance(messages, list) and messages else messages
        raise FileProblem(f"{name}: {message}", name)
    return serializer.validated_data


class UploadView(APIView):
    parser_classes = [MultiPartParser, FormParser]
    form_class: type[serializers.Serializer]

    def _upload(self, request, slug: str):
        """The farm, the checked form and the file's bytes; refusals are raised."""
        farm = get_object_or_404(farms_of(request.user), slug=slug)
        require_role(request.user, farm.pk, CAN_COMMAND, "upload files")
        form = checked(self.form_class(data=request.data))
        upload = form["file"]
        imports.check_upload_size(upload.size)
        return farm, form, upload.read()


class RouteUpload(UploadView):
    form_class = RouteUploadSerializer

    @extend_schema(
        request={"multipart/form-data": RouteUploadSerializer},
        responses={201: RouteParsedSerializer, 200: RouteParsedSerializer, 400: ProblemSerializer},
    )
    def post(self, request, slug: str) -> Response:
        """Upload a waypoint file as a route; with preview=1 only parse and show it."""
        try:
            farm, form, data = self._upload(request, slug)
            filename = form["file"].name
            if form["preview"]:
                parsed = imports.parse_route(farm=farm, data=data, filename=filename)
                return Response(_route_answer(None, parsed))
            field = _field_of(farm, form.get("field"))
            route, parsed = imports.import_route(
                farm=farm,
                data=data,
                filename=filename,
                name=form.get("name"),
                purpose=form["purpose"],
                field=field,
                by=request.user,
            )
        except FileProblem as refused:
            return problem(refused.message, refused.where)
        return Response(_route_answer(route, parsed), status=status.HTTP_201_CREATED)


def _field_of(farm, field_id: int | None) -> Field | None:
    if field_id is None:
        return None
    field = Field.objects.filter(farm=farm, pk=field_id).first()
    if field is None:
        raise FileProblem("no such field on this farm", "field")
    return field


def _route_answer(route: Route | None, parsed) -> dict:
    return {
        "route": RouteSerializer(route).data if route else None,
        "points": [[lat, lon] for lat, lon in parsed.points],
        "waypoints": len(parsed.points),
        "length_m": parsed.length_m,
        "format": parsed.format,
        "warnings": parsed.warnings,
    }


class FieldUpload(UploadView):
    form_class = FieldUploadSerializer

    @extend_schema(
        request={"multipart/form-data": FieldUploadSerializer},
        responses={201: FieldParsedSerializer, 200: FieldParsedSerializer, 400: ProblemSerializer},
    )
    def post(self, request, slug: str) -> Response:
        """Upload a field boundary; with preview=1 only parse and show it."""
        try:
            farm, form, data = self._upload(request, slug)
            filename = form["file"].name
            if form["preview"]:
                parsed = imports.parse_field(farm=farm, data=data, filename=filename)
                return Response(_field_answer(None, parsed))
            field, parsed = imports.import_field(
                farm=farm,
                data=data,
                filename=filename,
                name=form.get("name"),
                headland_m=form.get("headland_m"),
                by=request.user,
            )
        except FileProblem as refused:
            return problem(refused.message, refused.where)
        return Response(_field_answer(field, parsed), status=status.HTTP_201_CREATED)


def _field_answer(field: Field | None, parsed) -> dict:
    return {
        "field": FieldSerializer(field).data if field else None,
        "boundary": imports.boundary_geojson(parsed),
        "area_ha": parsed.area_ha,
        "format": parsed.format,
        "warnings": parsed.warnings,
    }


class FormatParameterIsOurs(DefaultContentNegotiation):
    """`?format=gpx` picks the file format here, not one of DRF's renderers."""

    def select_renderer(self, request, renderers, format_suffix=None):
        return renderers[0], renderers[0].media_type


FORMAT_PARAMETER = OpenApiParameter(
    "format",
    OpenApiTypes.STR,
    enum=sorted(EXPORT_FORMATS),
    required=True,
    description="the file format",
)


def export_format(request) -> str | None:
    fmt = request.query_params.get("format", "")
    return fmt if fmt in EXPORT_FORMATS else None


def file_response(data: bytes, fmt: str, name: str) -> HttpResponse:
    content_type, suffix = EXPORT_FORMATS[fmt]
    response = HttpResponse(data, content_type=content_type)
    response["Content-Disposition"] = f'attachment; filename="{slugify(name) or "route"}.{suffix}"'
    return response


def _bad_format() -> Response:
    return problem(f"format must be one of {', '.join(sorted(EXPORT_FORMATS))}", "format")


class RouteExport(APIView):
    content_negotiation_class = FormatParameterIsOurs

    @extend_schema(
        parameters=[FORMAT_PARAMETER],
        responses={200: OpenApiTypes.BINARY, 400: ProblemSerializer},
    )
    def get(self, request, pk: int):
        """The route as a GPX, KML, GeoJSON or CSV file."""
        route = get_object_or_404(Route.objects.filter(farm__in=farms_of(request.user)), pk=pk)
        fmt = export_format(request)
        if fmt is None:
            return _bad_format()
        points = [(lat, lon) for lat, lon in route.points]
        return file_response(write_route(points, route.speeds, fmt, route.name), fmt, route.name)


class TrackExport(APIView):
    content_negotiation_class = FormatParameterIsOurs

    @extend_schema(
        parameters=[
            FORMAT_PARAMETER,
            OpenApiParameter("start", OpenApiTypes.DATETIME),
            OpenApiParameter("end", OpenApiTypes.DATETIME),
        ],
        responses={200: OpenApiTypes.BINARY, 400: ProblemSerializer},
    )
    def get(self, request, pk: int):
        """Where the vehicle drove between start and end, as a file (a GPX track)."""
        vehicles = Vehicle.objects.filter(farm__in=farms_of(request.user))
        vehicle = get_object_or_404(vehicles, pk=pk)
        fmt = export_format(request)
        if fmt is None:
            return _bad_format()
        try:
            start, end = _time(request, "start"), _time(request, "end")
            if fmt == "gpx":  # streamed, so any length of track (vehicles/tracks.py)
                return gpx_download(request, vehicle, start, end)
            rows = _track_rows(vehicle, start, end)
        except FileProblem as refused:
            return problem(refused.message, refused.where)
        points = [(lat, lon) for _, lat, lon, _ in rows]
        speeds = [speed for *_, speed in rows]
        times = [t for t, *_ in rows]
        name = f"{vehicle.name} {times[0]:%Y-%m-%d %H%M}"
        return file_response(write_route(points, speeds, fmt, name, times=times), fmt, name)


def _time(request, name: str):
    text = request.query_params.get(name)
    if not text:
        return None
    try:
        return moment(text, zone_required=False)  # without a zone: UTC
    except ValueError as problem:
        raise FileProblem(f"{name} {problem}", name) from None


def _track_rows(vehicle: Vehicle, start, end) -> list[tuple]:
    limit = imports.limits().max_points
    samples = TelemetrySample.objects.for_track(vehicle, start, end)
    rows = list(samples.values_list("t", "lat", "lon", "speed")[: limit + 1])
    if not rows:
        raise FileProblem("the vehicle recorded no positions in that time range", "start")
    if len(rows) > limit:
        raise FileProblem(f"more than {limit:,} positions; choose a shorter time range", "end")
    return rows


class FieldCoverage(APIView):
    @extend_schema(
        request=CoverageSerializer,
        responses={
            201: CoveragePlanSerializer,
            200: CoveragePlanSerializer,
            400: ProblemSerializer,
        },
    )
    def post(self, request, pk: int) -> Response:
        """Plan a boustrophedon route over the field (a Route for Follow waypoints)."""
        field = get_object_or_404(Field.objects.filter(farm__in=farms_of(request.user)), pk=pk)
        require_role(request.user, field.farm_id, CAN_COMMAND, "plan coverage")
        try:
            options = dict(checked(CoverageSerializer(data=request.data)))
            preview = options.pop("preview")
            route, plan = imports.plan_field_coverage(
                field=field,
                request=imports.CoverageRequest(**options),
                save=not preview,
                by=request.user,
                bounds=coverage_bounds.bounds_for(field, in_request=True),
            )
        except (ValueError, FileProblem) as failed:
            return problem(getattr(failed, "message", str(failed)), getattr(failed, "where", ""))
        answer = _coverage_answer(route, plan)
        return Response(answer, status=status.HTTP_200_OK if preview else status.HTTP_201_CREATED)


def _coverage_answer(route: Route | None, plan) -> dict:
    return {
        "route": RouteSerializer(route).data if route else None,
        "points": [[lat, lon] for lat, lon in plan.points],
        "coverage_pct": plan.coverage_pct,
        "length_m": plan.length_m,
        "swath_count": plan.swath_count,
        "angle_deg": plan.angle_deg,
        "formation_width_m": plan.formation_width_m,
        "inner_area_ha": plan.inner_area_ha,
        "warnings": plan.warnings,
    }
