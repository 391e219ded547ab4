"""ASGI entry point: HTTP through Django, websockets through Channels (Daphne serves both)."""

import os

from django.core.asgi import get_asgi_application

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "fleet.settings")
django_asgi_app = get_asgi_application()

from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from channels.security.websocket import AllowedHostsOriginValidator  # noqa: E402

from fleet.routing import websocket_urlpatterns  # noqa: E402
from vehicles.agent_asgi import with_fast_reports  # noqa: E402

application = ProtocolTypeRouter(
    {
        # Agents' reports take a lean route in front of Django (vehicles/agent_asgi.py).
        "http": with_fast_reports(django_asgi_app),
        "websocket": AllowedHostsOriginValidator(
            AuthMiddlewareStack(URLRouter(websocket_urlpatterns))
        ),
    }
)
