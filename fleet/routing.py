from django.urls import path

from fleet.consumers import LiveConsumer

websocket_urlpatterns = [
    path("ws/farms/<slug:slug>/live/", LiveConsumer.as_asgi()),
]
