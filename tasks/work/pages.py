"""The work log page (filters: field, machine, day range) and a field's work on a day."""

from datetime import date

from django.contrib.auth.decorators import login_required
from django.shortcuts import get_object_or_404, render
from django.utils import timezone
from django.utils.translation import gettext as _

from fleet.models import Field
from fleet.page_context import farm_context
from fleet.permissions import farms_of
from tasks.work.models import WorkArea, WorkRecord

MAX_ROWS = 500


def _day(text: str | None) -> date | None:
    try:
        return date.fromisoformat(text) if text and len(text) == 10 else None
    except ValueError:
        return None


def _id(text: str | None) -> int | None:
    return int(text) if text and text.isdigit() and len(text) < 18 else None


@login_required
def work_log(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    query = request.GET
    chosen = {
        "field": _id(query.get("field")),
        "vehicle": _id(query.get("vehicle")),
        "day_from": _day(query.get("day_from")),
        "day_to": _day(query.get("day_to")),
    }
    records = WorkRecord.objects.filter(farm=farm).select_related("field", "vehicle", "task")
    for lookup, name in (
        ("field_id", "field"),
        ("vehicle_id", "vehicle"),
        ("day__gte", "day_from"),
        ("day__lte", "day_to"),
    ):
        if chosen[name] is not None:
            records = records.filter(**{lookup: chosen[name]})
    context = farm_context(request, farm) | {
        "records": records[:MAX_ROWS],
        "fields": farm.fields.order_by("name"),
        "vehicles": farm.vehicles.order_by("name"),
        "chosen": chosen,
        "csv_query": request.GET.urlencode(),
    }
    return render(request, "tasks/work_log.html", context)


@login_required
def field_work(request, slug: str, field_id: int):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    field = get_object_or_404(Field, pk=field_id, farm=farm)
    day = _day(request.GET.get("day")) or timezone.now().date()
    area = WorkArea.objects.filter(field=field, day=day).defer("raster").first()
    field_m2 = field.area_ha * 10_000 or 1.0
    here = {"field": {"id": field.id, "name": field.name, "boundary": field.boundary}}
    context = farm_context(request, farm, **here, day=day.isoformat()) | {
        "field": field,
        "day": day,
        "covered_pct": 100 * (area.covered_m2 / field_m2) if area else 0.0,
        "twice_pct": 100 * (area.twice_m2 / field_m2) if area else 0.0,
        "covered_ha": area.covered_m2 / 10_000 if area else 0.0,
        "records": WorkRecord.objects.filter(field=field, day=day).select_related("vehicle"),
        "title": _("%(field)s on %(day)s") % {"field": field.name, "day": day.isoformat()},
    }
    return render(request, "tasks/field_work.html", context)
