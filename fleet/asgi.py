"""ASGI entry point: HTTP through Django, websockets through Channels.

`python -m fleet.server` serves it (fleet/server.py). The body limit is the
outermost layer: an oversized request is refused before any other part reads it.
"""

import os

from django.core.asgi import get_asgi_application

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "fleet.settings")
django_asgi_app = get_asgi_application()

from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from channels.security.websocket import AllowedHostsOriginValidator  # noqa: E402

from fleet.body_limit import BodyLimit  # noqa: E402
from fleet.routing import websocket_urlpatterns  # noqa: E402
from vehicles.agent.route import with_fast_reports  # noqa: E402

application = BodyLimit(
    ProtocolTypeRouter(
        {
            # Agents' reports take a lean route in front of Django (vehicles/agent/route.py).
            "http": with_fast_reports(django_asgi_app),
            "websocket": AllowedHostsOriginValidator(
                AuthMiddlewareStack(URLRouter(websocket_urlpatterns))
            ),
        }
    )
)
