"""The project's URLs, and one trivial view: what the framework alone costs per request.

The trivial view runs behind the same server, middleware and URL resolver as the
agent's report and answers a small JSON body without reading the request, so the
ingest benchmark can print the report's figure as a share of the framework's own.
"""

import orjson
from django.http import HttpRequest, HttpResponse
from django.urls import path
from django.views.decorators.csrf import csrf_exempt

from fleet.urls import urlpatterns as fleet_urlpatterns


@csrf_exempt
async def noop(request: HttpRequest) -> HttpResponse:
    return HttpResponse(orjson.dumps({"ok": True}), content_type="application/json")


# Last, so resolving the project's own URLs costs what it does in production.
urlpatterns = [*fleet_urlpatterns, path("bench/noop", noop)]
