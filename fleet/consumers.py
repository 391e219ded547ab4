"""The live map's websocket: one group per farm, members only.

On connect the browser gets a snapshot (vehicles, recent tasks and events, the
server's clock); after that every message of the farm's group. Vehicle
messages are coalesced per vehicle: a robot reporting at 10 Hz would otherwise
flood a phone on a weak link, so each browser gets at most one vehicle message
per LIVE_MIN_INTERVAL per vehicle, the newest one (task progress likewise). The
first message after a quiet spell goes out at once, so coalescing never adds
latency to a single move.
"""

import asyncio
import time

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer
from django.conf import settings
from django.utils import timezone

from fleet.live import farm_group
from fleet.models import Farm
from tasks.models import Task
from vehicles.models import Event, Vehicle, iso_ms

RECENT_TASKS = 30
RECENT_EVENTS = 30
CLOSE_FORBIDDEN = 4403
# Messages that carry a whole state, so a newer one makes an older one useless:
# a robot at 10 Hz sends ten positions and ten task progresses a second.
COALESCED = {"vehicle", "task"}


class LiveConsumer(AsyncJsonWebsocketConsumer):
    group: str | None = None

    async def connect(self):
        user = self.scope.get("user")
        slug = self.scope["url_route"]["kwargs"]["slug"]
        self.farm_id = await self._member_farm(user, slug)
        if self.farm_id is None:
            # Closing before accept turns the handshake into a 403.
            await self.close(code=CLOSE_FORBIDDEN)
            return
        self.min_interval = settings.LIVE_MIN_INTERVAL
        self.last_sent: dict[tuple, float] = {}
        self.pending: dict[tuple, tuple[str, dict]] = {}
        self.timers: dict[tuple, asyncio.TimerHandle] = {}
        # Join before accepting, so nothing sent between snapshot and join is lost.
        self.group = farm_group(self.farm_id)
        await self.channel_layer.group_add(self.group, self.channel_name)
        await self.accept()
        await self.send_json(await self._snapshot())

    async def disconnect(self, code):
        for timer in getattr(self, "timers", {}).values():
            timer.cancel()
        if self.group:
            await self.channel_layer.group_discard(self.group, self.channel_name)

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

    async def farm_message(self, message):
        kind, payload = message["kind"], message["payload"]
        if kind in COALESCED and "id" in payload:
            await self._send_coalesced((kind, payload["id"]), kind, payload)
        else:
            await self.send_json({"type": kind, **payload})

    async def _send_coalesced(self, key: tuple, kind: str, payload: dict) -> None:
        wait = self.last_sent.get(key, -1e9) + self.min_interval - time.monotonic()
        if wait <= 0 and key not in self.pending:
            await self._emit(key, kind, payload)
            return
        # Newest wins: a later message replaces the one still waiting (each is a full state).
        self.pending[key] = (kind, payload)
        if key not in self.timers:
            loop = asyncio.get_running_loop()
            self.timers[key] = loop.call_later(
                max(wait, 0), lambda: asyncio.ensure_future(self._flush(key))
            )

    async def _flush(self, key: tuple) -> None:
        self.timers.pop(key, None)
        waiting = self.pending.pop(key, None)
        if waiting is not None:
            await self._emit(key, *waiting)

    async def _emit(self, key: tuple, kind: str, payload: dict) -> None:
        self.last_sent[key] = time.monotonic()
        await self.send_json({"type": kind, "server_time": iso_ms(timezone.now()), **payload})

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
    def _snapshot(self) -> dict:
        return {
            "type": "snapshot",
            "server_time": iso_ms(timezone.now()),
            "offline_after": settings.OFFLINE_AFTER,
            "vehicles": [v.live_state() for v in Vehicle.objects.filter(farm_id=self.farm_id)],
            "tasks": _recent_tasks(self.farm_id),
            "events": [
                e.as_message() for e in Event.objects.filter(farm_id=self.farm_id)[:RECENT_EVENTS]
            ],
        }


def _recent_tasks(farm_id: int) -> list[dict]:
    """Every open task and the latest finished ones: the task panel's first picture."""
    tasks = Task.objects.filter(vehicle__farm_id=farm_id).select_related("vehicle")
    open_ids = set(tasks.open().values_list("id", flat=True))
    recent = list(tasks.exclude(id__in=open_ids)[:RECENT_TASKS])
    return [t.as_message() for t in [*tasks.filter(id__in=open_ids), *recent]]
