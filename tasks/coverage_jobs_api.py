"""Farmer API: coverage planning as a background job, for fields too large to plan in a request.

POST /api/v1/fields/<pk>/coverage/jobs starts one (the same options as the
synchronous /coverage, without preview) and answers 202 with its id; the page
polls GET /api/v1/coverage/jobs/<id> for {"state", "progress", "route_id", ...}.
"""

from django.shortcuts import get_object_or_404
from drf_spectacular.utils import extend_schema
from rest_framework import serializers, status
from rest_framework.decorators import api_view
from rest_framework.exceptions import NotFound
from rest_framework.response import Response

from fleet.models import CAN_COMMAND, Field
from fleet.permissions import farms_of, require_role, role_in
from tasks import coverage_bounds, jobs
from tasks.coverage import PlanRefused
from tasks.imports import CoverageRequest
from tasks.serializers import CoverageSerializer


class CoverageJobRequestSerializer(CoverageSerializer):
    preview = None  # type: ignore[assignment]  # DRF: None takes the field out; a job always makes a Route


class CoverageJobSerializer(serializers.Serializer):
    job = serializers.CharField()
    state = serializers.ChoiceField(["queued", "running", "done", "failed"])
    progress = serializers.FloatField()
    field_id = serializers.IntegerField()
    route_id = serializers.IntegerField(required=False)
    coverage_pct = serializers.FloatField(required=False)
    warnings = serializers.ListField(child=serializers.CharField(), required=False)
    error = serializers.CharField(required=False)


@extend_schema(request=CoverageJobRequestSerializer, responses={202: CoverageJobSerializer})
@api_view(["POST"])
def start_coverage_job(request, pk: int):
    """Plan the field's coverage in the background; poll the answer's job."""
    field = get_object_or_404(Field.objects.filter(farm__in=farms_of(request.user)), pk=pk)
    require_role(request.user, field.farm_id, CAN_COMMAND, "plan coverage")
    options = CoverageJobRequestSerializer(data=request.data)
    options.is_valid(raise_exception=True)
    plan = CoverageRequest(**options.validated_data)
    try:
        coverage_bounds.check(field, plan)  # now, not minutes later in the job
    except (PlanRefused, ValueError) as refused:
        where = getattr(refused, "where", "") or "field"
        raise serializers.ValidationError({where: str(refused)}) from None
    job_id = jobs.start_coverage_plan(field=field, request=plan, by=request.user)
    return Response(_answer(job_id), status=status.HTTP_202_ACCEPTED)


@extend_schema(responses={200: CoverageJobSerializer})
@api_view(["GET"])
def coverage_job(request, job_id: str):
    """How far a coverage plan has come, and its Route once done."""
    return Response(_answer(job_id, request.user))


def _answer(job_id: str, user=None) -> dict:
    progress = jobs.coverage_progress(job_id)
    if progress is None:
        raise NotFound("no such coverage job")
    farm_id = (
        Field.objects.filter(pk=progress.get("field_id", 0))
        .values_list("farm_id", flat=True)
        .first()
    )
    # Another farm's job is as unknown as a made-up one.
    if user is not None and (farm_id is None or role_in(user, farm_id) is None):
        raise NotFound("no such coverage job")
    return {"job": job_id, **progress}
