"""One feed per farm per server process, shared by every live map open on that farm.

With a subscription per browser, each report's message was pulled from the
channel layer, coalesced and turned into JSON once per browser and sent in a
frame of its own; with Redis each browser's own pull was the bottleneck
(bench/live.py: 4 s behind at 20 vehicles and 20 dashboards). Here the process
pulls a message once, coalesces it once, and every LIVE_TICK sends each browser
one frame, {"type": "batch", "messages": [...]}, with everything that changed.

Coalescing: vehicle and task messages carry a whole state, so a newer one makes
an older one useless. A vehicle (or task) goes out at most once per
LIVE_MIN_INTERVAL, the newest state, and the first after a quiet spell at once.
The default (0.1 s) lets a vehicle at 5-10 Hz through and thins anything faster;
holding a 5 Hz vehicle's states for longer would add that hold to its latency.
"""

from __future__ import annotations

import asyncio
import itertools
import time
import weakref
from typing import Protocol

import orjson
from channels.layers import get_channel_layer
from django.conf import settings
from django.utils import timezone

from fleet.live import GroupReader, farm_group
from vehicles.models import iso_ms

COALESCED = {"vehicle", "task"}


class Browser(Protocol):
    def offer(self, frame: str) -> None: ...


class FarmFeed:
    def __init__(self, farm_id: int) -> None:
        self.farm_id = farm_id
        self.browsers: set[Browser] = set()
        self.pending: dict[object, dict] = {}  # what the next frame carries, in order
        self.held: dict[tuple, dict] = {}  # newer states waiting for their interval
        self.last_sent: dict[tuple, float] = {}
        self.last_flush = -1e9
        self.flush_timer: asyncio.TimerHandle | None = None
        self.release_timers: dict[tuple, asyncio.TimerHandle] = {}
        self.reader = GroupReader(
            farm_group(farm_id), self._on_message, f"live feed of farm {farm_id}"
        )
        self.serial = itertools.count()

    async def start(self) -> None:
        await self.reader.start(get_channel_layer())

    async def stop(self) -> None:
        for timer in [self.flush_timer, *self.release_timers.values()]:
            if timer:
                timer.cancel()
        await self.reader.stop()

    def _on_message(self, message: dict) -> None:
        # One message, or several sent together (fleet.live.send_soon).
        batch = message.get("type") == "farm.batch"
        for item in message.get("items", []) if batch else [message]:
            if item.get("type") == "farm.message":
                self.take(item["kind"], item["payload"])

    def take(self, kind: str, payload: dict) -> None:
        message = {"type": kind, **payload}
        if kind not in COALESCED or "id" not in payload:
            self._queue(next(self.serial), message)
            return
        key = (kind, payload["id"])
        wait = self.last_sent.get(key, -1e9) + settings.LIVE_MIN_INTERVAL - time.monotonic()
        if wait <= 0 and key not in self.held:
            self._queue(key, message)
            return
        self.held[key] = message  # newest wins
        if key not in self.release_timers:
            loop = asyncio.get_running_loop()
            self.release_timers[key] = loop.call_later(max(wait, 0), self._release, key)

    def _release(self, key: tuple) -> None:
        self.release_timers.pop(key, None)
        message = self.held.pop(key, None)
        if message is not None:
            self._queue(key, message)

    def _queue(self, key, message: dict) -> None:
        if isinstance(key, tuple):
            self.last_sent[key] = time.monotonic()
        self.pending[key] = message
        if self.flush_timer is None:
            wait = max(0.0, self.last_flush + settings.LIVE_TICK - time.monotonic())
            self.flush_timer = asyncio.get_running_loop().call_later(wait, self._flush)

    def _flush(self) -> None:
        self.flush_timer, self.last_flush = None, time.monotonic()
        if not self.pending:
            return
        # Forget what no longer holds anything back (a farm sees new tasks all day).
        horizon = self.last_flush - settings.LIVE_MIN_INTERVAL
        self.last_sent = {k: t for k, t in self.last_sent.items() if t > horizon}
        frame = orjson.dumps(
            {
                "type": "batch",
                "server_time": iso_ms(timezone.now()),
                "messages": list(self.pending.values()),
            }
        ).decode()
        self.pending = {}
        for browser in list(self.browsers):
            browser.offer(frame)


class Feeds:
    """The feeds of one event loop (one server process; each test has its own loop)."""

    def __init__(self) -> None:
        self.by_farm: dict[int, FarmFeed] = {}
        self.lock = asyncio.Lock()

    async def join(self, farm_id: int, browser: Browser) -> None:
        async with self.lock:
            feed = self.by_farm.get(farm_id)
            if feed is None:
                feed = FarmFeed(farm_id)
                await feed.start()  # kept only once it has joined the farm's group
                self.by_farm[farm_id] = feed
            feed.browsers.add(browser)

    async def leave(self, farm_id: int, browser: Browser) -> None:
        async with self.lock:
            feed = self.by_farm.get(farm_id)
            if feed is None:
                return
            feed.browsers.discard(browser)
            if not feed.browsers:
                del self.by_farm[farm_id]
                await feed.stop()


_feeds: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, Feeds] = weakref.WeakKeyDictionary()


def feeds() -> Feeds:
    loop = asyncio.get_running_loop()
    if loop not in _feeds:
        _feeds[loop] = Feeds()
    return _feeds[loop]
