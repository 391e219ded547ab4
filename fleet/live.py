"""Sending live messages to a farm's browsers.

The channel layer delivers at most once: it is for live display, never for
work that must happen. Messages go out on commit, so a browser never sees a
row that was rolled back.
"""

import asyncio
import threading

from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer
from django.db import transaction

_thread = threading.local()


def farm_group(farm_id: int) -> str:
    return f"farm.{farm_id}"


def send_to_farm(farm_id: int, kind: str, payload: dict) -> None:
    """Queue a live message for the farm's group, sent when the transaction commits."""
    message = {"type": "farm.message", "kind": kind, "payload": payload}
    transaction.on_commit(lambda: _send(farm_group(farm_id), message))


def send_from_thread_to(loop: asyncio.AbstractEventLoop) -> None:
    """From now on this thread hands its messages to `loop` and does not wait for them.

    For a thread whose time is precious (the agent reports' database thread):
    async_to_sync would hold it until the busy event loop had sent each message.
    """
    _thread.loop = loop


def _send(group: str, message: dict) -> None:
    layer = get_channel_layer()
    if layer is None:
        return
    loop = getattr(_thread, "loop", None)
    if loop is not None and not loop.is_closed():
        asyncio.run_coroutine_threadsafe(layer.group_send(group, message), loop)
    else:
        async_to_sync(layer.group_send)(group, message)
