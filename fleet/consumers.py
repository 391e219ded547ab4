"""The live map's websocket: members only, fed by the process's farm feed.

On connect the browser gets a snapshot (vehicles, recent tasks and events, the
server's clock); after that the farm feed's frames (fleet/live_feed.py: one
frame per tick with every change, vehicle and task states coalesced). A browser
that falls behind (a phone on a weak link) is not sent a growing backlog: it
gets a fresh snapshot when it catches up, as after a reconnect.
"""

import asyncio
import json

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer, AsyncWebsocketConsumer
from django.conf import settings
from django.utils import timezone

from fleet.live import NO_CHANNEL_LAYER
from fleet.live_feed import feeds
from fleet.models import Farm
from tasks.models import Task
from vehicles.models import Event, Vehicle, iso_ms

RECENT_TASKS = 30
RECENT_EVENTS = 30
CLOSE_FORBIDDEN = 4403
CLOSE_NOT_FOUND = 4404
CLOSE_TOO_LARGE = 4413
# A browser sends pings ({"type": "ping"}, a few dozen bytes); anything near this is not one.
MAX_FRAME_BYTES = 4096
NOT_JSON = {"type": "error", "error": 'frames must be JSON text, like {"type": "ping"}'}
# Frames waiting for a slow browser before it is resynchronised with a snapshot:
# about two seconds of a busy farm at the default LIVE_TICK (20 ms).
MAX_BACKLOG = 100


class LiveConsumer(AsyncJsonWebsocketConsumer):
    farm_id: int | None = None
    sender: asyncio.Future | None = None
    # No channel of its own: the farm feed listens for the whole process. Channels
    # would otherwise give every browser a channel and, with Redis, a receive loop
    # of its own that is never sent anything (and logs a time-out as it closes).
    channel_layer_alias = NO_CHANNEL_LAYER

    async def connect(self):
        user = self.scope.get("user")
        slug = self.scope["url_route"]["kwargs"]["slug"]
        farm_id = await self._member_farm(user, slug)
        if farm_id is None:
            # Closing before accept turns the handshake into a 403.
            await self.close(code=CLOSE_FORBIDDEN)
            return
        self.outbox: list[str] = []
        self.resync, self.ready, self.sender = False, False, None
        # Join before the snapshot is read, so nothing that changes after it is lost;
        # frames wait in the outbox until the snapshot has gone out.
        self.farm_id = farm_id
        await feeds().join(farm_id, self)
        try:
            await self.accept()
            await self.send_json(await self._snapshot(farm_id))
        except BaseException:
            await feeds().leave(farm_id, self)  # no disconnect follows a failed connect
            self.farm_id = None
            raise
        self.ready = True
        self._send_soon()

    async def disconnect(self, code):
        if self.farm_id is not None:
            await feeds().leave(self.farm_id, self)
        if self.sender:
            self.sender.cancel()

    def offer(self, frame: str) -> None:
        """A frame from the farm feed."""
        self.outbox.append(frame)
        if len(self.outbox) > MAX_BACKLOG:
            self.outbox.clear()
            self.resync = True
        self._send_soon()

    def _send_soon(self) -> None:
        if self.ready and (self.sender is None or self.sender.done()):
            self.sender = asyncio.ensure_future(self._send_waiting())

    async def _send_waiting(self) -> None:
        # One sender per browser: a slow socket waits here, never in the feed.
        farm_id = self.farm_id
        if farm_id is None:  # the connection was refused: nothing is sent
            return
        while self.outbox or self.resync:
            if self.resync:
                self.resync = False
                self.outbox.clear()
                await self.send_json(await self._snapshot(farm_id))
            else:
                await self.send(text_data=self.outbox.pop(0))

    async def receive(self, text_data=None, bytes_data=None, **kwargs):
        """A frame from the browser: JSON text of a few bytes, or an answer saying so;
        a frame far larger than a ping closes the socket (4413), never an error (1011)."""
        if len(text_data or bytes_data or "") > MAX_FRAME_BYTES:
            await self.close(code=CLOSE_TOO_LARGE)
            return
        try:
            content = json.loads(text_data) if text_data is not None else None
        except ValueError:
            content = None
        if content is None:
            await self.send_json(NOT_JSON)
            return
        await self.receive_json(content)

    async def receive_json(self, content, **kwargs):
        # The browser pings to notice a dead link (phones drop sockets silently)
        # and to keep its clock offset fresh for judging who is offline.
        # Each ping also re-checks the membership, so a member removed from the farm
        # loses the live view within one ping (5 s) instead of at the next reconnect.
        if isinstance(content, dict) and content.get("type") == "ping":
            slug = self.scope["url_route"]["kwargs"]["slug"]
            if await self._member_farm(self.scope.get("user"), slug) != self.farm_id:
                await self.close(code=CLOSE_FORBIDDEN)
                return
            await self.send_json({"type": "pong", "server_time": iso_ms(timezone.now())})

    @database_sync_to_async
    def _member_farm(self, user, slug: str) -> int | None:
        if user is None or not user.is_authenticated:
            return None
        return (
            Farm.objects.filter(slug=slug, memberships__user=user)
            .values_list("id", flat=True)
            .first()
        )

    @database_sync_to_async
    def _snapshot(self, farm_id: int) -> dict:
        return {
            "type": "snapshot",
            "server_time": iso_ms(timezone.now()),
            "offline_after": settings.OFFLINE_AFTER,
            "vehicles": [v.live_state() for v in Vehicle.objects.filter(farm_id=farm_id)],
            "tasks": _recent_tasks(farm_id),
            "events": [
                e.as_message() for e in Event.objects.filter(farm_id=farm_id)[:RECENT_EVENTS]
            ],
        }


def _recent_tasks(farm_id: int) -> list[dict]:
    """Every open task and the latest finished ones: the task panel's first picture."""
    tasks = Task.objects.filter(vehicle__farm_id=farm_id).select_related("vehicle")
    open_ids = set(tasks.open().values_list("id", flat=True))
    recent = list(tasks.exclude(id__in=open_ids)[:RECENT_TASKS])
    return [t.as_message() for t in [*tasks.filter(id__in=open_ids), *recent]]


class NoSuchSocket(AsyncWebsocketConsumer):
    """Any websocket path that is not a farm's live map: refused at the handshake (a
    close before accept is a 403), not a 500 from the router finding no route."""

    async def connect(self):
        await self.close(code=CLOSE_NOT_FOUND)
