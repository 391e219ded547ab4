"""Session analysis of a finished Follow leader task, from its recorded telemetry:
loading and replaying the session (load.py), its figures of merit (metrics.py) and
the paper's figures (figures.py), each computed once per task and kept in the cache.
"""

from django.core.cache import cache

from tasks.analysis.figures import figure_13_png, figure_15_png
from tasks.analysis.load import NotAnalysable, Session, check_analysable, load_session
from tasks.analysis.metrics import figures_of_merit, path_length_m, straight_mask, turn_ends
from tasks.models import Task
from vehicles.models import TelemetrySample

__all__ = [
    "FIGURES",
    "NotAnalysable",
    "Session",
    "analyse_session",
    "cached_figure",
    "cached_metrics",
    "figure_13_png",
    "figure_15_png",
    "figures_of_merit",
    "load_session",
    "path_length_m",
    "straight_mask",
    "turn_ends",
]

CACHE_S = 7 * 24 * 3600
FIGURES = ("figure13", "figure15")


def _cache_key(task: Task, what: str) -> str:
    """Per task and sample count: a robot's buffered samples may still arrive after the end.

    v2: the join is counted apart from the following (older results mixed them)."""
    start, end = task.started_at or task.created_at, task.finished_at
    counts = [
        TelemetrySample.objects.filter(vehicle_id=v, t__gte=start, t__lte=end).count()
        if v is not None
        else 0
        for v in (task.vehicle_id, task.leader_id)
    ]
    return f"follow-analysis:v2:{task.id}:{counts[0]}:{counts[1]}:{what}"


def cached_metrics(task: Task) -> dict:
    check_analysable(task)
    key = _cache_key(task, "metrics")
    found = cache.get(key)
    if found is None:
        found = figures_of_merit(load_session(task))
        cache.set(key, found, CACHE_S)
    return found


def cached_figure(task: Task, name: str) -> bytes:
    check_analysable(task)
    key = _cache_key(task, name)
    found = cache.get(key)
    if found is None:
        draw = figure_13_png if name == "figure13" else figure_15_png
        found = draw(load_session(task))
        cache.set(key, found, CACHE_S)
    return found


def analyse_session(task: Task) -> dict:
    """JSON-able result for the job shell (tasks.jobs.render_session_analysis)."""
    result: dict = {"task": task.id}
    try:
        result["metrics"] = cached_metrics(task)
    except NotAnalysable as problem:
        result["error"] = str(problem)
    return result
