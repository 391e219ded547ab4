"""The doorbell: a vehicle hears at once that the farmer gave it a command.

A vehicle learns its commands from the answers to its reports (docs/protocol.md),
so at 5 Hz a Stop waited up to 200 ms for the next report to be sent. The agent
also keeps one request open here: `POST /api/agent/v1/wait` with the command
revision it last heard, answered as soon as a command (Stop, a task, a cancel)
is committed for that vehicle, or after WAIT_S with nothing new. The agent then
sends its next report at once and hears the command in that report's answer, as
before: the report answer stays the one source of commands, so a doorbell that
is lost, late or unreachable costs only the old report-period delay.

One listener per server process takes every ring from the channel layer and
wakes that vehicle's wait, so a thousand waiting vehicles are one channel, not a
thousand, and a vehicle has at most one wait per process: a newer one answers
the older (an agent that reconnected has given up on it anyway).
"""

from __future__ import annotations

import asyncio
import logging
import time
import weakref

from channels.db import database_sync_to_async
from channels.layers import get_channel_layer

from fleet.live import send_on_commit
from vehicles.models import Vehicle

WAIT_S = 20.0  # well under the idle time-outs of proxies and mobile networks
GROUP = "doorbell"
REJOIN_S = 3600.0  # both channel layers forget a group's members after a day
log = logging.getLogger(__name__)


def ring(vehicle_id: int) -> None:
    """For every command given to a vehicle: ring its doorbell when the command is
    committed (a ring before the commit would send the vehicle to read old news)."""
    send_on_commit(GROUP, {"type": "vehicle.ring", "vehicle": vehicle_id})


async def wait_for_command(vehicle_id: int, known_revision: int | None,
                           gone: asyncio.Future | None = None) -> int | None:
    """The vehicle's command revision once it differs from `known_revision`, or
    after WAIT_S, or when the agent has gone (`gone` done); None if the vehicle no
    longer exists. It listens before it reads, so a command committed in between
    is never missed, and it reads again at the end, so a lost ring is caught."""
    bells = await _bells()
    rung = bells.expect(vehicle_id)
    try:
        revision = await _revision(vehicle_id)
        if revision is None or revision != known_revision:
            return revision
        await asyncio.wait([rung, *([gone] if gone else [])], timeout=WAIT_S,
                           return_when=asyncio.FIRST_COMPLETED)
        return await _revision(vehicle_id)
    finally:
        bells.forget(vehicle_id, rung)


@database_sync_to_async
def _revision(vehicle_id: int) -> int | None:
    return Vehicle.objects.filter(pk=vehicle_id).values_list("revision", flat=True).first()


class Bells:
    """The process's listener and the waits it wakes, by vehicle."""

    def __init__(self) -> None:
        self.waiting: dict[int, asyncio.Future] = {}
        self.channel = ""
        self.reader: asyncio.Task | None = None
        self.joined = 0.0
        self.lock = asyncio.Lock()

    async def listen(self) -> None:
        """Join the doorbell group once per process (again if the reader ended)."""
        layer = get_channel_layer()
        async with self.lock:
            if layer is None or (self.reader and not self.reader.done()):
                return
            self.channel = await layer.new_channel()
            await layer.group_add(GROUP, self.channel)
            self.joined = time.monotonic()
            self.reader = asyncio.ensure_future(self._read(layer))

    def expect(self, vehicle_id: int) -> asyncio.Future:
        older = self.waiting.get(vehicle_id)
        if older is not None and not older.done():
            older.set_result(None)
        self.waiting[vehicle_id] = asyncio.get_running_loop().create_future()
        return self.waiting[vehicle_id]

    def forget(self, vehicle_id: int, rung: asyncio.Future) -> None:
        if self.waiting.get(vehicle_id) is rung:
            del self.waiting[vehicle_id]

    async def _read(self, layer) -> None:
        while True:
            try:
                if time.monotonic() - self.joined > REJOIN_S:
                    await layer.group_add(GROUP, self.channel)
                    self.joined = time.monotonic()
                message = await asyncio.wait_for(layer.receive(self.channel), REJOIN_S)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - the layer's server is away; waits time out
                log.warning("doorbell: channel layer unavailable, retrying", exc_info=True)
                await asyncio.sleep(1.0)
                continue
            rung = self.waiting.get(message.get("vehicle"))
            if rung is not None and not rung.done():
                rung.set_result(None)


_by_loop: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, Bells] = \
    weakref.WeakKeyDictionary()


async def _bells() -> Bells:
    loop = asyncio.get_running_loop()
    if loop not in _by_loop:
        _by_loop[loop] = Bells()
    await _by_loop[loop].listen()
    return _by_loop[loop]
