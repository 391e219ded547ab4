"""Session analysis pages: pick a finished Follow leader task, read its figures-of-merit.

Members of the farm (viewers too) may read them; another farm's task is a 404.
"""

from django.contrib.auth.decorators import login_required
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, render
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy

from fleet.page_context import farm_context
from fleet.permissions import farms_of
from fleet.units import distance, number
from tasks import analysis
from tasks.models import FINISHED_STATES, Task
from vehicles.commands import Command

# What each figure-of-merit means to the farmer, in the order the page lists them: the
# join first (the drive from where the robot started until it first held its place),
# then the following (from the join on), then what counts the whole session.
JOIN_METRICS = [
    ("join_s", gettext_lazy("Time to reach its place (under 0.2 m for 2 s)"), "s"),
    ("join_distance_m", gettext_lazy("Driven to reach its place"), "m"),
]
FOLLOW_METRICS = [
    ("rms_slot_error_straight_m", gettext_lazy("Slot error in the rows, rms"), "m"),
    ("max_slot_error_straight_m", gettext_lazy("Slot error in the rows, worst"), "m"),
    ("max_slot_error_turn_m", gettext_lazy("Slot error in the headland turns, worst"), "m"),
    (
        "reconverge_s",
        gettext_lazy("Back in the slot after a turn (under 0.2 m for 2 s), worst"),
        "s",
    ),
    ("mean_leader_distance_m", gettext_lazy("Distance to the tractor, mean"), "m"),
    ("rms_heading_error_deg", gettext_lazy("Heading against the tractor's, rms"), "°"),
    ("saturated_fraction", gettext_lazy("Share of the time at the speed or steering limit"), ""),
    (
        "rms_reported_slot_error_straight_m",
        gettext_lazy("Slot error in the rows as the robot measured it, rms"),
        "m",
    ),
    ("rms_cross_track_straight_m", gettext_lazy("Beside the line in the rows, rms"), "m"),
    ("rms_along_track_straight_m", gettext_lazy("Ahead or behind in the rows, rms"), "m"),
    ("reconverge_per_turn_s", gettext_lazy("Back in the slot, turn by turn"), "s"),
    ("turns", gettext_lazy("Turns followed by a row long enough to judge reconvergence"), ""),
]
SESSION_METRICS = [
    ("min_separation_m", gettext_lazy("Closest to the tractor"), "m"),
    ("duration_s", gettext_lazy("Duration analysed"), "s"),
    ("samples", gettext_lazy("Robot samples analysed"), ""),
]


def metric_groups(merit: dict) -> list[tuple[str, list[tuple[str, str, str]]]]:
    """The research table's sections: (heading, [(label, value, key)])."""
    joined = merit.get("join_s") is not None
    following = (
        _("Following, from when it reached its place")
        if joined
        else _("Following, the whole session (it never held its place)")
    )
    sections = [
        (_("On its way to its place"), JOIN_METRICS),
        (following, FOLLOW_METRICS),
        (_("The whole session"), SESSION_METRICS),
    ]
    return [
        (heading, [(str(label), shown(key, merit, unit), key) for key, label, unit in rows])
        for heading, rows in sections
    ]


def _farm_task(request, slug: str, task_id: int):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    task = get_object_or_404(
        Task.objects.select_related("vehicle__farm", "leader"), pk=task_id, vehicle__farm=farm
    )
    return farm, task


def shown(key: str, merit: dict, unit: str) -> str:
    """One figure-of-merit as the farmer reads it."""
    value = merit.get(key)
    if key == "reconverge_per_turn_s":
        words = [_("never") if v is None else _figure(v, unit) for v in value or []]
        return ", ".join(words) or _("no turn to judge")
    if value is None:
        never = key == "join_s" or key == "reconverge_s" and merit.get("turns")
        return _("never") if never else "—"
    if key == "saturated_fraction" and isinstance(value, int | float):
        return f"{number(value * 100, 0)} %"
    return _figure(value, unit)


def _figure(value, unit: str) -> str:
    # Three significant digits: centimetres in the slot, tenths of a metre when far off.
    plain = f"{value:.3g}" if isinstance(value, float) and abs(value) < 1000 else f"{value:.0f}"
    digits = len(plain.split(".")[1]) if "." in plain and "e" not in plain else 0
    return f"{number(value, digits)} {unit}".strip()


def in_words(merit: dict) -> list[str]:
    """The session as a farmer would tell it: how it reached its place, then how it kept
    it in the rows and after the turns, and how close it came to the tractor."""
    said = [_join_in_words(merit)]
    said += _rows_in_words(merit)
    back = merit.get("reconverge_s")
    if back is not None and merit.get("turns"):
        said.append(_("It came back within %(s)s s after each turn.") % {"s": number(back)})
    elif merit.get("turns"):
        said.append(_("After at least one turn it did not get back into its place."))
    closest = merit.get("min_separation_m")
    if isinstance(closest, int | float):
        said.append(
            _("It was never closer than %(m)s m to the tractor.") % {"m": number(closest, 1)}
        )
    return said


def _join_in_words(merit: dict) -> str:
    took, driven = merit.get("join_s"), merit.get("join_distance_m")
    if took is None or driven is None:
        return _(
            "It never settled into its place (within 20 cm for 2 s), "
            "so the figures below count the whole session."
        )
    if merit.get("joined_after_s") == 0.0:
        return _("It was in its place from the start.")
    return _("It reached its place after %(time)s and %(distance)s of driving.") % {
        "time": duration(took),
        "distance": distance(driven),
    }


def _rows_in_words(merit: dict) -> list[str]:
    rows = merit.get("max_slot_error_straight_m")
    if not isinstance(rows, int | float):
        return []
    if merit.get("join_s") is None:
        return [_("In the rows it was up to %(m)s from its place.") % {"m": _figure(rows, "m")}]
    if merit.get("joined_after_s") == 0.0:
        return [_("It kept its place within %(cm)s cm in the rows.") % {"cm": number(rows * 100)}]
    return [
        _("After that it kept its place within %(cm)s cm in the rows.") % {"cm": number(rows * 100)}
    ]


def duration(seconds: float) -> str:
    """A time as a farmer says it: "47 s", "1 min 47 s", "12 min"."""
    whole = round(seconds)
    if whole < 60:
        return _("%(s)s s") % {"s": whole}
    minutes, rest = divmod(whole, 60)
    if rest == 0:
        return _("%(min)s min") % {"min": minutes}
    return _("%(min)s min %(s)s s") % {"min": minutes, "s": rest}


MODES = {
    "back": gettext_lazy("behind"),
    "left": gettext_lazy("left"),
    "right": gettext_lazy("right"),
}


def mode_label(params: dict | None) -> str:
    mode = (params or {}).get("mode")
    if not isinstance(mode, str) or not mode:
        return "—"
    return str(MODES.get(mode, mode))


@login_required
def session_list(request, slug: str):
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    tasks = (
        Task.objects.filter(
            vehicle__farm=farm,
            kind=Command.FOLLOW_LEADER,
            state__in=FINISHED_STATES,
            finished_at__isnull=False,
        )
        .select_related("vehicle", "leader")
        .order_by("-finished_at")[:200]
    )
    rows = [(task, mode_label(task.params)) for task in tasks]
    context = farm_context(request, farm) | {"tasks": rows, "task": None}
    return render(request, "tasks/analysis.html", context)


@login_required
def session_detail(request, slug: str, task_id: int):
    farm, task = _farm_task(request, slug, task_id)
    context = farm_context(request, farm) | {
        "task": task,
        "params": task.params or {},
        "mode_label": mode_label(task.params),
    }
    try:
        merit = analysis.cached_metrics(task)
    except analysis.NotAnalysable as problem:
        context["problem"] = str(problem)
    else:
        context["summary"] = in_words(merit)
        context["metric_groups"] = metric_groups(merit)
        context["figures"] = analysis.FIGURES
    return render(request, "tasks/analysis.html", context)


@login_required
def session_figure(request, slug: str, task_id: int, name: str):
    _, task = _farm_task(request, slug, task_id)
    if name not in analysis.FIGURES:
        raise Http404("no such figure")
    try:
        png = analysis.cached_figure(task, name)
    except analysis.NotAnalysable as problem:
        raise Http404(str(problem)) from None
    response = HttpResponse(png, content_type="image/png")
    response["Cache-Control"] = "private, max-age=300"
    return response
