"""URLs: pages, the farmer API (/api/v1/), the agent protocol (/api/agent/v1/), docs."""

from django.contrib import admin
from django.contrib.auth import views as auth_views
from django.urls import include, path, re_path
from django.views.i18n import JavaScriptCatalog
from drf_spectacular.views import SpectacularAPIView, SpectacularSwaggerView
from rest_framework.routers import DefaultRouter

from fleet import api as fleet_api
from fleet import cab, notification_api, pages
from tasks import api as tasks_api
from tasks import coverage_jobs_api
from tasks.work import api as work_api
from tasks.work import pages as work_pages
from vehicles import api as vehicles_api
from vehicles.agent import views as agent_api

router = DefaultRouter()
router.register("farms", fleet_api.FarmViewSet, basename="farm")
router.register("fields", fleet_api.FieldViewSet, basename="field")
router.register("places", fleet_api.PlaceViewSet, basename="place")
router.register("vehicles", vehicles_api.VehicleViewSet, basename="vehicle")
router.register("events", vehicles_api.EventViewSet, basename="event")
router.register("routes", tasks_api.RouteViewSet, basename="route")
router.register("tasks", tasks_api.TaskViewSet, basename="task")
router.register("work", work_api.WorkRecordViewSet, basename="work")

urlpatterns = [
    path("", pages.home, name="home"),
    path("farms/<slug:slug>/", pages.dashboard, name="dashboard"),
    path("farms/<slug:slug>/fleet/", pages.fleet, name="fleet"),
    path("login/", auth_views.LoginView.as_view(), name="login"),
    path("logout/", auth_views.LogoutView.as_view(), name="logout"),
    path("admin/", admin.site.urls),
    # The language picker posts to i18n/setlang/ (it remembers the choice in a cookie);
    # the pages' scripts take their words from the catalog.
    path("i18n/", include("django.conf.urls.i18n")),
    # Only the fleet's own words (LOCALE_PATHS): every app's catalogue took seconds to load.
    path("jsi18n/", JavaScriptCatalog.as_view(packages=["fleet"]), name="javascript-catalog"),
    path("api/agent/v1/report", agent_api.report, name="agent-report"),
    path("api/agent/v1/camera", agent_api.camera, name="agent-camera"),
    path("api/v1/farms/<slug:slug>/stop-all", tasks_api.stop_all, name="stop-all"),
    path("api/v1/farms/<slug:slug>/release-all", tasks_api.release_all, name="release-all"),
    path(
        "api/v1/farms/<slug:slug>/events/acknowledge-all",
        vehicles_api.acknowledge_all,
        name="acknowledge-all",
    ),
    path(
        "api/v1/farms/<slug:slug>/notifications",
        notification_api.my_notifications,
        name="my-notifications",
    ),
    path(
        "api/v1/fields/<int:pk>/coverage/jobs",
        coverage_jobs_api.start_coverage_job,
        name="coverage-job-start",
    ),
    re_path(  # a job's id is a uuid4 in hex (tasks/jobs.py); anything else is no job
        r"^api/v1/coverage/jobs/(?P<job_id>[0-9a-f]{32})$",
        coverage_jobs_api.coverage_job,
        name="coverage-job",
    ),
    path("", include("tasks.upload_urls")),
    path("", include("tasks.analysis_urls")),
    path("cab/<int:vehicle_id>/", cab.cab, name="cab"),
    path("cab/<int:vehicle_id>/state.json", cab.cab_state, name="cab-state"),
    # The export as the docs name it, without the router's trailing slash (same view).
    path(
        "api/v1/work/<int:pk>/export",
        work_api.WorkRecordViewSet.as_view(
            {"get": "export"},
            renderer_classes=work_api.EXPORT_RENDERERS,
            schema=None,
        ),
        name="work-export-file",
    ),
    path("farms/<slug:slug>/work/", work_pages.work_log, name="work-log"),
    path(
        "farms/<slug:slug>/fields/<int:field_id>/work/",
        work_pages.field_work,
        name="field-work",
    ),
    path("api/v1/", include(router.urls)),
    path("api/schema/", SpectacularAPIView.as_view(), name="schema"),
    path("api/docs/", SpectacularSwaggerView.as_view(url_name="schema"), name="docs"),
]
