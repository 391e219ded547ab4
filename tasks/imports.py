"""Uploaded files become Routes and Fields; fields get coverage routes.

One workflow for the command line, the REST upload and the upload page, so
all three accept and refuse the same files with the same words. Everything
is checked before anything is written, and the write is one transaction:
a refused file leaves nothing behind.
"""

import json
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import PurePath

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction
from django.utils.translation import gettext as _
from shapely.geometry import mapping

from fleet.models import Farm, Field
from fleet.shapes import polygon_from_geojson
from tasks.coverage import Bounds, CoveragePlan, plan_coverage
from tasks.formats import (
    FileProblem,
    Limits,
    ParsedField,
    ParsedFields,
    ParsedRoute,
    read_fields,
    read_route,
)
from tasks.formats.problems import megabytes
from tasks.formats.validate import check_inside, check_near, route_length_m
from tasks.models import Purpose, Route
from vehicles import rules

# A farm without a fence takes routes and fields this close to its yard.
MAX_DISTANCE_M = 50_000.0


def limits() -> Limits:
    return Limits(
        max_bytes=settings.UPLOAD_MAX_BYTES,
        max_points=settings.UPLOAD_MAX_POINTS,
        max_jump_m=settings.UPLOAD_MAX_JUMP_M,
    )


def max_distance_m() -> float:
    return float(getattr(settings, "UPLOAD_MAX_DISTANCE_M", MAX_DISTANCE_M))


def check_upload_size(size: int) -> None:
    """Refuse an oversized upload before reading it into memory."""
    limit = settings.UPLOAD_MAX_BYTES
    if size > limit:
        raise FileProblem(
            _("the file is %(size)s MB; the limit is %(limit)s MB")
            % {"size": megabytes(size), "limit": megabytes(limit)}
        )


def parse_route(
    *,
    farm: Farm,
    data: bytes,
    filename: str,
    line: str | None = None,
    companions: Mapping[str, bytes] | None = None,
) -> ParsedRoute:
    """The file's route, checked against the farm's fence, or its yard when it has none."""
    parsed = read_route(data, filename, limits(), line=line, companions=companions)
    if farm.boundary:
        check_inside(parsed.points, parsed.places, polygon_from_geojson(farm.boundary))
    else:
        check_near(parsed.points, parsed.places, (farm.lat, farm.lon), max_distance_m())
    return parsed


def import_route(
    *,
    farm: Farm,
    data: bytes,
    filename: str,
    name: str | None = None,
    purpose: str = Purpose.WORK,
    field: Field | None = None,
    line: str | None = None,
    companions: Mapping[str, bytes] | None = None,
    by=None,
) -> tuple[Route, ParsedRoute]:
    if purpose not in Purpose.values:
        raise FileProblem(
            _("purpose must be one of %(choices)s") % {"choices": ", ".join(Purpose.values)},
            "purpose",
        )
    if field is not None and field.farm_id != farm.id:
        raise FileProblem(_("no such field on this farm"), "field")
    with _failure_recorded(farm, filename, by):
        parsed = parse_route(
            farm=farm, data=data, filename=filename, line=line, companions=companions
        )
    name = _free_name(Route, farm, name or parsed.name or _stem(filename), name is not None)
    with _name_guard(name), transaction.atomic():
        route = Route.objects.create(
            farm=farm,
            name=name,
            purpose=purpose,
            field=field,
            points=[[lat, lon] for lat, lon in parsed.points],
            speeds=parsed.speeds,
            length_m=parsed.length_m,
            source_name=PurePath(filename).name[:255],
            source_format=parsed.format,
            created_by=by,
        )
    return route, parsed


def parse_fields(
    *,
    farm: Farm,
    data: bytes,
    filename: str,
    only: list[str] | None = None,
    companions: Mapping[str, bytes] | None = None,
) -> ParsedFields:
    """Every field of the file (or those picked), each checked against the farm."""
    parsed = read_fields(data, filename, limits(), only=only, companions=companions)
    fence = polygon_from_geojson(farm.boundary) if farm.boundary else None
    for field in parsed.fields:
        if fence is None:
            corners = _corners(field.boundary)
            check_near(
                corners, [field.where] * len(corners), (farm.lat, farm.lon), max_distance_m()
            )
        elif not fence.covers(field.boundary):
            # A warning, not a refusal: the fence is often drawn later and more roughly.
            field.warnings.append(_("part of the field lies outside the farm's fence"))
    return parsed


def _corners(boundary) -> list[tuple[float, float]]:
    return [
        (lat, lon)
        for polygon in getattr(boundary, "geoms", [boundary])
        for lon, lat, *_ in polygon.exterior.coords
    ]


def import_fields(
    *,
    farm: Farm,
    data: bytes,
    filename: str,
    name: str | None = None,
    only: list[str] | None = None,
    headland_m: float | None = None,
    companions: Mapping[str, bytes] | None = None,
    by=None,
) -> tuple[list[Field], ParsedFields]:
    """One Field per field of the file (or per picked one), all or none saved.

    A name the farm already has is refused, naming the file's field and the
    farm's: importing a file twice must not give "North (2)" beside "North".
    `name` renames the file's one field (or the one picked).
    """
    with _failure_recorded(farm, filename, by):
        parsed = parse_fields(
            farm=farm, data=data, filename=filename, only=only, companions=companions
        )
        if name is not None:
            if len(parsed.fields) > 1:
                raise FileProblem(
                    _("a name is for one field, and the file has %(count)s; pick the one to name")
                    % {"count": len(parsed.fields)},
                    "name",
                )
            parsed.fields[0].name = name.strip()[:100]
        fields = [_field(farm, f, headland_m) for f in parsed.fields]
        _refuse_taken_names(farm, parsed)
    names = [f.name for f in fields]
    with _name_guard(", ".join(names)), transaction.atomic():
        for field in fields:
            field.save()
    return fields, parsed


def _field(farm: Farm, parsed: ParsedField, headland_m: float | None) -> Field:
    field = Field(farm=farm, name=parsed.name or "", boundary=boundary_geojson(parsed))
    if headland_m is not None:
        field.headland_m = headland_m
    try:
        field.clean()  # the area, measured on the ellipsoid
    except ValidationError as problem:
        raise FileProblem("; ".join(problem.messages), parsed.where) from None
    return field


def _refuse_taken_names(farm: Farm, parsed: ParsedFields) -> None:
    taken = {n.lower(): n for n in Field.objects.filter(farm=farm).values_list("name", flat=True)}
    for field in parsed.fields:
        existing = taken.get((field.name or "").lower())
        if existing is not None:
            raise FileProblem(
                _(
                    "the file's field '%(name)s' (%(where)s) has the name of the farm's field "
                    "'%(existing)s'; rename one of them, or pick other fields"
                )
                % {"name": field.name, "where": field.where or _("the file"), "existing": existing},
                "name",
            )


def import_field(
    *, farm: Farm, data: bytes, filename: str, name: str | None = None, **options
) -> tuple[Field, ParsedField]:
    """A one-field file's Field (the shape older callers use)."""
    fields, parsed = import_fields(farm=farm, data=data, filename=filename, name=name, **options)
    return fields[0], parsed.fields[0]


@contextmanager
def _failure_recorded(farm: Farm, filename: str, by):
    """A refused file becomes a "file import failed" Event (previews are not recorded)."""
    try:
        yield
    except FileProblem as problem:
        rules.import_failed(
            farm_id=farm.id, file_name=PurePath(filename).name, problem=str(problem), by=by
        )
        raise


def boundary_geojson(parsed: ParsedField) -> dict:
    # Through JSON so tuples become the lists a JSONField gives back.
    return json.loads(json.dumps(mapping(parsed.boundary)))


@dataclass
class CoverageRequest:
    working_width_m: float
    min_turn_radius_m: float = 0.0
    headland_m: float | None = None
    angle_deg: float | None = None
    followers: int = 0
    name: str | None = None


def plan_field_coverage(
    *,
    field: Field,
    request: CoverageRequest,
    save: bool = True,
    by=None,
    on_progress=None,
    bounds: Bounds | None = None,
) -> tuple[Route | None, CoveragePlan]:
    """A boustrophedon Route for Follow waypoints over the field's inner area, within
    `bounds` (tasks/coverage_bounds.py)."""
    headland = field.headland_m if request.headland_m is None else request.headland_m
    plan = plan_coverage(
        polygon_from_geojson(field.boundary),
        request.working_width_m,
        headland,
        request.min_turn_radius_m,
        angle_deg=request.angle_deg,
        followers=request.followers,
        on_progress=on_progress,
        start_latlon=field.entry(),
        bounds=bounds,
    )
    if not save:
        return None, plan
    wanted = request.name or f"{field.name}: {plan.formation_width_m:g} m at {plan.angle_deg:g}°"
    with transaction.atomic():
        route = Route.objects.create(
            farm_id=field.farm_id,
            name=_free_name(Route, field.farm, wanted, request.name is not None),
            purpose=Purpose.WORK,
            field=field,
            points=[[lat, lon] for lat, lon in plan.points],
            length_m=route_length_m(plan.points),  # geodesic, as every stored length
            working_legs=[[list(a), list(b)] for a, b in plan.working_legs],
            source_name=f"coverage of {field.name}"[:255],
            source_format="coverage",
            created_by=by,
        )
    return route, plan


@contextmanager
def _name_guard(name: str):
    # Two uploads of one name at once: the database's constraint decides, not a 500.
    try:
        yield
    except IntegrityError:
        raise FileProblem(
            _("the farm already has one called '%(name)s'") % {"name": name}, "name"
        ) from None


def _stem(filename: str) -> str:
    return PurePath(filename).stem[:100] or "Upload"


def _free_name(model, farm: Farm, wanted: str, insist: bool) -> str:
    """The wanted name, or (when the file chose it) the first free "name (2)"."""
    wanted = wanted.strip()[:100] or "Upload"
    taken = set(model.objects.filter(farm=farm).values_list("name", flat=True))
    if wanted not in taken:
        return wanted
    if insist:
        # Only routes are named here (fields are checked by _refuse_taken_names).
        raise FileProblem(
            _("the farm already has a route called '%(name)s'") % {"name": wanted}, "name"
        )
    number = 2
    while f"{wanted[:94]} ({number})" in taken:
        number += 1
    return f"{wanted[:94]} ({number})"
