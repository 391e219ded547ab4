"""Farmer API: the work records (`/api/v1/work/`), their exports and the map's swaths."""

from datetime import date

from django.db.models import Q
from django.http import HttpResponse
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, extend_schema, extend_schema_view
from rest_framework import mixins, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import ValidationError
from rest_framework.renderers import BaseRenderer, JSONRenderer
from rest_framework.response import Response
from rest_framework.settings import api_settings

from fleet.api_base import FormatNamed
from fleet.permissions import farms_of
from fleet.query import choice_param, farm_param, filter_parameters, id_param
from tasks.work import export
from tasks.work.models import RecordKind, WorkArea, WorkRecord, WorkSwath
from tasks.work.serializers import EXPORT_FORMATS, SwathsSerializer, WorkRecordSerializer

MAX_CSV_ROWS = 10_000
MAX_SWATHS = 500  # pieces per answer; the map asks again with ?after=


class _Download(BaseRenderer):
    """A format the view answers itself (a file); its errors are JSON."""

    def render(self, data, accepted_media_type=None, renderer_context=None):
        return JSONRenderer().render(data)


class CSVRenderer(_Download):
    media_type, format = "text/csv", "csv"


class ISOXMLRenderer(_Download):
    media_type, format = "application/zip", "isoxml"


class GeoJSONRenderer(_Download):
    media_type, format = "application/geo+json", "geojson"


EXPORT_RENDERERS = [ISOXMLRenderer, GeoJSONRenderer, CSVRenderer]


def day_param(request, name: str) -> date | None:
    text = request.query_params.get(name)
    if not text:
        return None
    try:
        return date.fromisoformat(text) if len(text) == 10 else _bad_day(name)
    except ValueError:
        return _bad_day(name)


def _bad_day(name: str):
    raise ValidationError({name: "must be a day, like 2026-12-18"})


WORK_FILTERS = [
    *filter_parameters(farm="slug", field="id", vehicle="id", task="id", kind=RecordKind.values),
    *(
        OpenApiParameter(name, OpenApiTypes.DATE, description=text)
        for name, text in (
            ("day", "this day"),
            ("day_from", "from this day on"),
            ("day_to", "up to this day"),
        )
    ),
]


@extend_schema_view(
    list=extend_schema(
        parameters=[
            *WORK_FILTERS,
            OpenApiParameter("format", OpenApiTypes.STR, enum=["json", "csv"]),
        ],
        responses={
            (200, "application/json"): WorkRecordSerializer(many=True),
            (200, "text/csv"): OpenApiTypes.BINARY,
        },
    )
)
class WorkRecordViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """What each machine did on each field: one record per task and one per field and day."""

    serializer_class = WorkRecordSerializer
    content_negotiation_class = FormatNamed

    def get_renderers(self):
        if self.action == "list":
            return [r() for r in (*api_settings.DEFAULT_RENDERER_CLASSES, CSVRenderer)]
        return super().get_renderers()

    def get_queryset(self):
        records = WorkRecord.objects.filter(farm__in=farms_of(self.request.user)).select_related(
            "farm", "field", "vehicle"
        )
        request = self.request
        for lookup, value in (
            ("farm__slug", farm_param(request)),
            ("field_id", id_param(request, "field")),
            ("vehicle_id", id_param(request, "vehicle")),
            ("task_id", id_param(request, "task")),
            ("kind", choice_param(request, "kind", RecordKind.values)),
            ("day", day_param(request, "day")),
            ("day__gte", day_param(request, "day_from")),
            ("day__lte", day_param(request, "day_to")),
        ):
            if value is not None:
                records = records.filter(**{lookup: value})
        return records

    def list(self, request, *args, **kwargs):
        if isinstance(request.accepted_renderer, CSVRenderer):
            records = self.get_queryset()[:MAX_CSV_ROWS]
            response = HttpResponse(export.as_csv(records), content_type="text/csv")
            response["Content-Disposition"] = 'attachment; filename="work.csv"'
            return response
        return super().list(request, *args, **kwargs)

    @extend_schema(
        parameters=[OpenApiParameter("format", OpenApiTypes.STR, enum=[*EXPORT_FORMATS])],
        responses={
            (200, "application/zip"): OpenApiTypes.BINARY,
            (200, "application/geo+json"): OpenApiTypes.OBJECT,
            (200, "text/csv"): OpenApiTypes.BINARY,
        },
    )
    @action(
        detail=True,
        methods=["get"],
        renderer_classes=EXPORT_RENDERERS,
        url_path="export",
        url_name="export",
    )
    def export(self, request, pk=None):
        """The record as ISOXML TaskData (zip), GeoJSON (the covered area with the record
        as properties) or CSV; `?format=` picks one (ISOXML when none is named)."""
        record = self.get_object()
        renderer = request.accepted_renderer
        name = f"work-{record.id}"
        if isinstance(renderer, ISOXMLRenderer):
            body, kind, name = export.as_isoxml(record), "application/zip", f"{name}-isoxml.zip"
        elif isinstance(renderer, GeoJSONRenderer):
            body, kind, name = (
                _json(export.as_geojson(record)),
                renderer.media_type,
                name + ".geojson",
            )
        else:
            body, kind, name = export.as_csv([record]).encode(), "text/csv", name + ".csv"
        response = HttpResponse(body, content_type=kind)
        response["Content-Disposition"] = f'attachment; filename="{name}"'
        return response

    def finalize_response(self, request, response, *args, **kwargs):
        # An error of a download (400, 404, an unknown format) is JSON, as everywhere.
        if isinstance(response, Response) and isinstance(
            getattr(request, "accepted_renderer", _Download()), _Download
        ):
            request.accepted_renderer = JSONRenderer()
            request.accepted_media_type = JSONRenderer.media_type
        return super().finalize_response(request, response, *args, **kwargs)

    @extend_schema(
        parameters=[
            *filter_parameters(farm="slug", field="id", vehicle="id", after="id"),
            OpenApiParameter("day", OpenApiTypes.DATE),
        ],
        responses={200: SwathsSerializer},
    )
    @action(detail=False, methods=["get"], pagination_class=None)
    def areas(self, request):
        """The worked swaths as GeoJSON, newest last: the map asks with `?after=` the
        `last` of its previous answer and draws what is new; with the covered and
        covered-twice areas of each field and day it touches."""
        farms = farms_of(request.user)
        pieces = WorkSwath.objects.filter(farm__in=farms).order_by("id")
        for lookup, value in (
            ("farm__slug", farm_param(request)),
            ("field_id", id_param(request, "field")),
            ("vehicle_id", id_param(request, "vehicle")),
            ("id__gt", id_param(request, "after")),
            ("day", day_param(request, "day")),
        ):
            if value is not None:
                pieces = pieces.filter(**{lookup: value})
        found = list(pieces[: MAX_SWATHS + 1])
        more, found = len(found) > MAX_SWATHS, found[:MAX_SWATHS]
        after = id_param(request, "after") or 0
        return Response(
            {
                "type": "FeatureCollection",
                "features": [_feature(piece) for piece in found],
                "last": found[-1].id if found else after,
                "more": more,
                "fields": _field_days(farms, {(p.field_id, p.day) for p in found}),
            }
        )


def _json(data) -> bytes:
    return JSONRenderer().render(data)


def _feature(piece: WorkSwath) -> dict:
    return {
        "type": "Feature",
        "id": piece.id,
        "geometry": piece.polygon,
        "properties": {
            "vehicle": piece.vehicle_id,
            "field": piece.field_id,
            "day": piece.day.isoformat(),
            "task": piece.task_id,
        },
    }


def _field_days(farms, keys: set) -> list[dict]:
    if not keys:
        return []
    wanted = Q()
    for field_id, day in keys:
        wanted |= Q(field_id=field_id, day=day)
    areas = WorkArea.objects.filter(wanted, field__farm__in=farms).select_related("field")
    return [_field_day(area) for area in areas.defer("raster")]


def _field_day(area: WorkArea) -> dict:
    field_m2 = area.field.area_ha * 10_000 or 1.0
    return {
        "field": area.field_id,
        "day": area.day.isoformat(),
        "covered_ha": area.covered_m2 / 10_000,
        "twice_ha": area.twice_m2 / 10_000,
        "share_covered": min(area.covered_m2 / field_m2, 1.0),
        "share_twice": min(area.twice_m2 / field_m2, 1.0),
    }
