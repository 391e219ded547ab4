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
the older (an agent that reconnected has given up on it anyway). The listener
leaves the group when the last wait ends.
"""

from __future__ import annotations

import asyncio
import weakref

from channels.db import database_sync_to_async
from channels.layers import get_channel_layer

from fleet.live import DOORBELL_GROUP, GroupReader
from vehicles.models import Vehicle

WAIT_S = 20.0  # well under the idle time-outs of proxies and mobile networks
GROUP = DOORBELL_GROUP  # rung by the task services (fleet.live.ring_doorbell)


async def wait_for_command(
    vehicle_id: int, known_revision: int | None, gone: asyncio.Future | None = None
) -> int | None:
    """The vehicle's command revision once it differs from `known_revision`, or
    after WAIT_S, or when the agent has gone (`gone` done); None if the vehicle no
    longer exists. It listens before it reads, so a command committed in between
    is never missed, and it reads again at the end, so a lost ring is caught."""
    bells = _bells()
    rung = await bells.expect(vehicle_id)
    try:
        revision = await _revision(vehicle_id)
        if revision is None or revision != known_revision:
            return revision
        await asyncio.wait(
            [rung, *([gone] if gone else [])], timeout=WAIT_S, return_when=asyncio.FIRST_COMPLETED
        )
        return await _revision(vehicle_id)
    finally:
        await bells.forget(vehicle_id, rung)


@database_sync_to_async
def _revision(vehicle_id: int) -> int | None:
    return Vehicle.objects.filter(pk=vehicle_id).values_list("revision", flat=True).first()


class Bells:
    """The process's listener and the waits it wakes, by vehicle."""

    def __init__(self) -> None:
        self.waiting: dict[int, asyncio.Future] = {}
        self.reader = GroupReader(GROUP, self._ring, "doorbell")
        self.lock = asyncio.Lock()

    async def expect(self, vehicle_id: int) -> asyncio.Future:
        """A wait of `vehicle_id`, listening once this returns."""
        layer = get_channel_layer()
        async with self.lock:
            if layer is not None and not self.reader.running():
                await self.reader.start(layer)
            older = self.waiting.get(vehicle_id)
            if older is not None and not older.done():
                older.set_result(None)
            self.waiting[vehicle_id] = asyncio.get_running_loop().create_future()
            return self.waiting[vehicle_id]

    async def forget(self, vehicle_id: int, rung: asyncio.Future) -> None:
        """The wait is over; the last one leaves the group, as a farm feed does when
        its last browser leaves (a listener outliving its event loop would hold
        channels_redis's receive lock on a closed loop)."""
        async with self.lock:
            if self.waiting.get(vehicle_id) is rung:
                del self.waiting[vehicle_id]
            if not self.waiting and self.reader.running():
                await self.reader.stop()

    def _ring(self, message: dict) -> None:
        rung = self.waiting.get(message.get("vehicle", -1))
        if rung is not None and not rung.done():
            rung.set_result(None)


_by_loop: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, Bells] = weakref.WeakKeyDictionary()


def _bells() -> Bells:
    loop = asyncio.get_running_loop()
    if loop not in _by_loop:
        _by_loop[loop] = Bells()
    return _by_loop[loop]
