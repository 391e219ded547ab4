"""Sending live messages to a farm's browsers.

The channel layer delivers at most once: it is for live display, never for
work that must happen. Messages go out on commit, so a browser never sees a
row that was rolled back.
"""

import asyncio
import logging
import threading
import time
from contextlib import contextmanager

from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer
from django.db import transaction

_held = threading.local()
log = logging.getLogger(__name__)
REJOIN_S = 3600.0  # both channel layers forget a group's members after a day


def farm_group(farm_id: int) -> str:
    return f"farm.{farm_id}"


def send_to_farm(farm_id: int, kind: str, payload: dict) -> None:
    """Queue a live message for the farm's group, sent when the transaction commits."""
    send_on_commit(farm_group(farm_id), {"type": "farm.message", "kind": kind, "payload": payload})


DOORBELL_GROUP = "doorbell"
# The alias of no channel layer, for a consumer that needs no channel of its own:
# Channels gives a consumer none for an alias CHANNEL_LAYERS does not configure
# (channels.layers.get_channel_layer, "or None if it is not configured"); a test in
# tests/fleet/test_live_consumer.py holds it to that.
NO_CHANNEL_LAYER = "no channel layer"


def ring_doorbell(vehicle_id: int) -> None:
    """For every command given to a vehicle: ring its doorbell (vehicles/agent/doorbell.py)
    when the command is committed (a ring before the commit would send the vehicle to
    read old news)."""
    send_on_commit(DOORBELL_GROUP, {"type": "vehicle.ring", "vehicle": vehicle_id})


def send_on_commit(group: str, message: dict) -> None:
    """Queue a message for a channel-layer group, sent when the transaction commits."""
    transaction.on_commit(lambda: _send(group, message))


@contextmanager
def held_messages():
    """Keep this thread's committed messages in a list instead of sending them.

    For the agents' report thread: sending from it would hop to the server's
    event loop and back while the thread (and, with SQLite, the process's only
    writer) waits; the report's coroutine sends them itself with send_held."""
    _held.messages = []
    try:
        yield _held.messages
    finally:
        del _held.messages


async def send_held(messages: list[tuple[str, dict]]) -> None:
    layer = get_channel_layer()
    if layer is not None:
        for group, message in messages:
            try:
                await layer.group_send(group, message)
            except Exception:  # noqa: BLE001 - see _send
                log.warning("live message to %s lost: channel layer unavailable", group)


def send_soon(messages: list[tuple[str, dict]]) -> None:
    """In the event loop: send held messages together with every other report
    group's of this turn of the loop, one channel-layer message per farm. With
    Redis each message is a round trip to send and another for each process to
    receive; at 500 reports a second those were the live map's backlog (bench/)."""
    loop = asyncio.get_running_loop()
    if loop not in _outbox:
        _outbox[loop] = []
        loop.call_soon(_flush, loop)
    _outbox[loop].extend(messages)


def _flush(loop: asyncio.AbstractEventLoop) -> None:
    farms: dict[str, list[dict]] = {}
    others = []
    for group, message in _outbox.pop(loop, []):
        if message.get("type") == "farm.message":
            farms.setdefault(group, []).append(message)
        else:
            others.append((group, message))
    batches = [
        (group, items[0] if len(items) == 1 else {"type": "farm.batch", "items": items})
        for group, items in farms.items()
    ]
    sending = asyncio.ensure_future(send_held(batches + others))
    _sending.add(sending)  # the loop keeps only weak references to its tasks
    sending.add_done_callback(_sending.discard)


_outbox: dict[asyncio.AbstractEventLoop, list[tuple[str, dict]]] = {}
_sending: set[asyncio.Future] = set()


class GroupReader:
    """A process's own channel in a channel-layer group, read for as long as it is
    wanted. A lost Redis is waited out, and the group is joined again before the
    channel layer forgets its members (a day, in both layers), so a display left
    on stays live. For the farm feeds (fleet/live_feed.py) and the doorbell
    (vehicles/agent/doorbell.py)."""

    def __init__(self, group: str, on_message, what: str) -> None:
        self.group, self.on_message, self.what = group, on_message, what
        self.channel = ""
        self.task: asyncio.Task | None = None
        self.joined = 0.0

    async def start(self, layer) -> None:
        """Joined once this returns: nothing sent to the group after it is missed."""
        self.layer = layer
        # The default prefix: channels_redis pulls every process-local channel
        # through one Redis list, named by the prefix and the process.
        self.channel = await layer.new_channel()
        await layer.group_add(self.group, self.channel)
        self.joined = time.monotonic()
        self.task = asyncio.ensure_future(self._read())

    def running(self) -> bool:
        return self.task is not None and not self.task.done()

    async def stop(self) -> None:
        if self.task:
            self.task.cancel()
            self.task = None
        try:
            await self.layer.group_discard(self.group, self.channel)
        except Exception:  # noqa: BLE001 - Redis away: the layer forgets the channel anyway
            log.warning("%s: could not leave %s", self.what, self.group)

    async def _read(self) -> None:
        while True:
            try:
                if time.monotonic() - self.joined > REJOIN_S:
                    await self.layer.group_add(self.group, self.channel)
                    self.joined = time.monotonic()
                message = await asyncio.wait_for(self.layer.receive(self.channel), REJOIN_S)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - the layer's server is away; try again
                log.warning("%s: channel layer unavailable, retrying", self.what, exc_info=True)
                # A Redis that comes back may have lost its groups (a restart without
                # persistence): join again at once, not in an hour.
                self.joined = float("-inf")
                await asyncio.sleep(1.0)
                continue
            self.on_message(message)


def _send(group: str, message: dict) -> None:
    held = getattr(_held, "messages", None)
    if held is not None:
        held.append((group, message))
        return
    layer = get_channel_layer()
    if layer is None:
        return
    try:
        async_to_sync(layer.group_send)(group, message)
    except Exception:  # noqa: BLE001 - Redis away: the work has committed all the same
        # A lost message must not turn a committed Stop into an error, nor keep
        # "Stop all" from the next vehicle: browsers resynchronise, and vehicles
        # hear every command in their reports' answers.
        log.warning("live message to %s lost: channel layer unavailable", group)
