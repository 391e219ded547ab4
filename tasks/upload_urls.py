"""URLs for files: uploads, exports, coverage planning, and the upload page."""

from django.urls import path

from tasks import pages, uploads

urlpatterns = [
    path("farms/<slug:slug>/upload/", pages.upload, name="upload"),
    path(
        "api/v1/farms/<slug:slug>/routes/upload",
        uploads.RouteUpload.as_view(),
        name="route-upload",
    ),
    path(
        "api/v1/farms/<slug:slug>/fields/upload",
        uploads.FieldUpload.as_view(),
        name="field-upload",
    ),
    path("api/v1/routes/<int:pk>/export", uploads.RouteExport.as_view(), name="route-export"),
    path(
        "api/v1/vehicles/<int:pk>/track/export",
        uploads.TrackExport.as_view(),
        name="track-export",
    ),
    path("api/v1/fields/<int:pk>/coverage", uploads.FieldCoverage.as_view(), name="coverage"),
]
