from django.urls import path, re_path

from fleet.consumers import LiveConsumer, NoSuchSocket

websocket_urlpatterns = [
    path("ws/farms/<slug:slug>/live/", LiveConsumer.as_asgi()),
    re_path(r"", NoSuchSocket.as_asgi()),  # last: every other path
]
