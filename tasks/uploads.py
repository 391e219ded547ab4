"""Farmer API for files: upload routes and fields (with a preview), export, coverage.

Members read and export; operators and owners upload and plan. Another
farm's routes, fields and vehicles are a 404. A refused file or bad input
is a 400 `{"error": ..., "where": ...}` naming the place, never a 500.
"""

from django.http import HttpResponse
from django.shortcuts import get_object_or_404
from django.utils.text import slugify
from django.utils.translation import gettext as _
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
from tasks.formats.problems import whole
from tasks.formats.validate import route_length_m
from tasks.models import Purpose, Route
from tasks.serializers import CoverageSerializer, RouteSerializer
from vehicles.models import TelemetrySample, Vehicle
from vehicles.track_download import gpx_download


class ProblemSerializer(serializers.Serializer):
    error = serializers.CharField()
    # Not always there: a body that is not even JSON is refused before any view runs.
    where = serializers.CharField(
        required=False, help_text="the row, line, feature or input at fault, or ''"
    )


class RouteUploadSerializer(serializers.Serializer):
    file = serializers.FileField(
        help_text="the file; an ISOXML TASKDATA.XML may bring its XFR files"
    )
    name = serializers.CharField(required=False, max_length=100)
    feature = serializers.CharField(
        required=False, max_length=200, help_text="the file's line of this name (default: first)"
    )
    purpose = serializers.ChoiceField(choices=Purpose.choices, default=Purpose.WORK)
    field = serializers.IntegerField(required=False, help_text="the field it leads to or works")
    preview = serializers.BooleanField(default=False, help_text="parse only, save nothing")


class FieldUploadSerializer(serializers.Serializer):
    file = serializers.FileField(
        help_text="the file; an ISOXML TASKDATA.XML may bring its XFR files"
    )
    name = serializers.CharField(
        required=False, max_length=100, help_text="a one-field file's name"
    )
    feature = serializers.ListField(
        child=serializers.CharField(max_length=200),
        required=False,
        help_text="the file's fields to import, by name (repeat it; default: every one)",
    )
    headland_m = serializers.FloatField(required=False, min_value=0, max_value=200)
    preview = serializers.BooleanField(default=False, help_text="parse only, save nothing")


class RouteParsedSerializer(serializers.Serializer):
    route = RouteSerializer(allow_null=True, help_text="null for a preview")
    points = serializers.ListField(child=serializers.ListField(child=serializers.FloatField()))
    waypoints = serializers.IntegerField()
    length_m = serializers.FloatField()
    format = serializers.CharField()
    warnings = serializers.ListField(child=serializers.CharField())
    lines = serializers.ListField(
        child=serializers.CharField(), help_text="every line the file offers, by name"
    )


class ParsedFieldSerializer(serializers.Serializer):
    name = serializers.CharField()
    where = serializers.CharField(help_text="the field's place in the file")
    boundary = serializers.JSONField(help_text="GeoJSON Polygon or MultiPolygon (lon, lat)")
    area_ha = serializers.FloatField()
    holes = serializers.IntegerField()
    overlap_ha = serializers.FloatField(help_text="how much the file's polygons overlapped")
    warnings = serializers.ListField(child=serializers.CharField())
    field = FieldSerializer(allow_null=True, help_text="null for a preview")


class FieldParsedSerializer(serializers.Serializer):
    # DRF's metaclass takes declared fields out of the class: `fields` is a field here.
    fields = ParsedFieldSerializer(  # type: ignore[assignment]
        many=True, help_text="one a field of the file (or picked)"
    )
    names = serializers.ListField(
        child=serializers.CharField(), help_text="every field the file holds, by name"
    )
    field = FieldSerializer(allow_null=True, help_text="the first field saved; null for a preview")
    boundary = serializers.JSONField(help_text="the first field's boundary")
    area_ha = serializers.FloatField(help_text="the first field's area")
    format = serializers.CharField()
    warnings = serializers.ListField(child=serializers.CharField())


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
        """The farm, the checked form, the file's bytes and the files sent beside it."""
        farm = get_object_or_404(farms_of(request.user), slug=slug)
        require_role(request.user, farm.pk, CAN_COMMAND, "upload files")
        form = checked(self.form_class(data=request.data))
        files = request.FILES.getlist("file") or [form["file"]]
        imports.check_upload_size(sum(f.size for f in files))
        main = _main_file(files)
        # ISOXML terminals write TASKDATA.XML with XFR files beside it; a folder's
        # files picked together arrive as several "file" parts.
        companions = {f.name: f.read() for f in files if f is not main}
        form["file"] = main
        return farm, form, main.read(), companions


def _main_file(files: list):
    return next((f for f in files if f.name.lower().endswith("taskdata.xml")), files[0])


class RouteUpload(UploadView):
    form_class = RouteUploadSerializer

    @extend_schema(
        request={"multipart/form-data": RouteUploadSerializer},
        responses={201: RouteParsedSerializer, 200: RouteParsedSerializer, 400: ProblemSerializer},
    )
    def post(self, request, slug: str) -> Response:
        """Upload a waypoint file as a route; with preview=1 only parse and show it."""
        try:
            farm, form, data, companions = self._upload(request, slug)
            filename = form["file"].name
            file = {"data": data, "filename": filename, "companions": companions}
            if form["preview"]:
                parsed = imports.parse_route(farm=farm, line=form.get("feature"), **file)
                return Response(_route_answer(None, parsed))
            field = _field_of(farm, form.get("field"))
            route, parsed = imports.import_route(
                farm=farm,
                name=form.get("name"),
                purpose=form["purpose"],
                field=field,
                line=form.get("feature"),
                by=request.user,
                **file,
            )
        except FileProblem as refused:
            return problem(refused.message, refused.where)
        return Response(_route_answer(route, parsed), status=status.HTTP_201_CREATED)


def _field_of(farm, field_id: int | None) -> Field | None:
    if field_id is None:
        return None
    field = Field.objects.filter(farm=farm, pk=field_id).first()
    if field is None:
        raise FileProblem(_("no such field on this farm"), "field")
    return field


def _route_answer(route: Route | None, parsed) -> dict:
    return {
        "route": RouteSerializer(route).data if route else None,
        "points": [[lat, lon] for lat, lon in parsed.points],
        "waypoints": len(parsed.points),
        "length_m": parsed.length_m,
        "format": parsed.format,
        "warnings": parsed.warnings,
        "lines": parsed.lines,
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
            farm, form, data, companions = self._upload(request, slug)
            file = {"data": data, "filename": form["file"].name, "companions": companions}
            only = form.get("feature") or None
            if form["preview"]:
                parsed = imports.parse_fields(farm=farm, only=only, **file)
                return Response(_fields_answer([], parsed))
            fields, parsed = imports.import_fields(
                farm=farm,
                name=form.get("name"),
                only=only,
                headland_m=form.get("headland_m"),
                by=request.user,
                **file,
            )
        except FileProblem as refused:
            return problem(refused.message, refused.where)
        return Response(_fields_answer(fields, parsed), status=status.HTTP_201_CREATED)


def _fields_answer(saved: list[Field], parsed) -> dict:
    fields = [
        {
            "name": found.name,
            "where": found.where,
            "boundary": imports.boundary_geojson(found),
            "area_ha": found.area_ha,
            "holes": found.holes,
            "overlap_ha": found.overlap_ha,
            "warnings": found.warnings,
            "field": FieldSerializer(saved[i]).data if saved else None,
        }
        for i, found in enumerate(parsed.fields)
    ]
    first = fields[0]
    return {
        "fields": fields,
        "names": parsed.names,
        "field": first["field"],
        "boundary": first["boundary"],
        "area_ha": first["area_ha"],
        "format": parsed.format,
        "warnings": first["warnings"] if len(fields) == 1 else parsed.warnings,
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
    choices = ", ".join(sorted(EXPORT_FORMATS))
    return problem(_("format must be one of %(choices)s") % {"choices": choices}, "format")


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
        raise FileProblem(_("the vehicle recorded no positions in that time range"), "start")
    if len(rows) > limit:
        raise FileProblem(
            _("more than %(limit)s positions; choose a shorter time range")
            % {"limit": whole(limit)},
            "end",
        )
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
        "length_m": route_length_m(plan.points),  # geodesic, as the stored route's
        "swath_count": plan.swath_count,
        "angle_deg": plan.angle_deg,
        "formation_width_m": plan.formation_width_m,
        "inner_area_ha": plan.inner_area_ha,
        "warnings": plan.warnings,
    }
