"""Sending live messages to a farm's browsers.

The channel layer delivers at most once: it is for live display, never for
work that must happen. Messages go out on commit, so a browser never sees a
row that was rolled back.
"""

from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer
from django.db import transaction


def farm_group(farm_id: int) -> str:
    return f"farm.{farm_id}"


def send_to_farm(farm_id: int, kind: str, payload: dict) -> None:
    """Queue a live message for the farm's group, sent when the transaction commits."""
    message = {"type": "farm.message", "kind": kind, "payload": payload}
    transaction.on_commit(lambda: _send(farm_group(farm_id), message))


def _send(group: str, message: dict) -> None:
    layer = get_channel_layer()
    if layer is not None:
        async_to_sync(layer.group_send)(group, message)
