"""URLs of the session analysis pages and their figures."""

from django.urls import path

from tasks import analysis_pages

urlpatterns = [
    path("farms/<slug:slug>/analysis/", analysis_pages.session_list, name="analysis-list"),
    path(
        "farms/<slug:slug>/tasks/<int:task_id>/analysis/",
        analysis_pages.session_detail,
        name="analysis",
    ),
    path(
        "farms/<slug:slug>/tasks/<int:task_id>/analysis/<str:name>.png",
        analysis_pages.session_figure,
        name="analysis-figure",
    ),
]
