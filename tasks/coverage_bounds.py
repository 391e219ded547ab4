"""The bounds of a field's coverage plan, from the settings and the field's farm: the
area and swath caps, the farm's fence (or its yard, for a farm without one), and the
time limit. A plan in a request gets a lower swath cap and a shorter limit, and is told
to run as a job instead; a job has the full ones."""

from django.conf import settings

from fleet.models import Field
from fleet.shapes import polygon_from_geojson
from tasks import coverage
from tasks.imports import CoverageRequest

AS_A_JOB = "plan it as a job instead (POST /api/v1/fields/{id}/coverage/jobs)"


def bounds_for(field: Field, *, in_request: bool) -> coverage.Bounds:
    farm = field.farm
    return coverage.Bounds(
        max_area_ha=settings.COVERAGE_MAX_AREA_HA,
        max_swaths=settings.COVERAGE_REQUEST_MAX_SWATHS
        if in_request
        else settings.COVERAGE_MAX_SWATHS,
        time_limit_s=settings.COVERAGE_REQUEST_TIME_LIMIT_S
        if in_request
        else settings.COVERAGE_JOB_TIME_LIMIT_S,
        fence_lonlat=polygon_from_geojson(farm.boundary) if farm.boundary else None,
        yard_latlon=(farm.lat, farm.lon),
        max_distance_m=settings.COVERAGE_MAX_DISTANCE_KM * 1000.0,
        instead=AS_A_JOB.format(id=field.id) if in_request else "",
    )


def check(field: Field, request: CoverageRequest) -> None:
    """PlanRefused if the job's plan would be over a bound: said before it is queued."""
    headland = field.headland_m if request.headland_m is None else request.headland_m
    coverage.check_bounds(
        polygon_from_geojson(field.boundary),
        request.working_width_m,
        headland,
        request.angle_deg,
        request.followers,
        bounds_for(field, in_request=False),
    )
