"""The doorbell: a vehicle hears at once that the farmer gave it a command.

A vehicle learns its commands from the answers to its reports (docs/protocol.md),
so at 5 Hz a Stop waited up to 200 ms for the next report to be sent. The agent
also keeps one request open here: `POST /api/agent/v1/wait` with the command
revision it last heard, answered as soon as a command (Stop, a task, a cancel)
is committed for that vehicle, or after WAIT_S with nothing new. The agent then
sends its next report at once and hears the command in that report's answer, as
before: the report answer stays the one source of commands, so a doorbell that
is lost, late or unreachable costs only the old report-period delay.
"""

from __future__ import annotations

import asyncio

from asgiref.sync import sync_to_async
from channels.layers import get_channel_layer

from fleet.live import send_on_commit
from vehicles.models import Vehicle

WAIT_S = 20.0  # well under the idle time-outs of proxies and mobile networks
RING = {"type": "vehicle.ring"}


def vehicle_group(vehicle_id: int) -> str:
    return f"vehicle.{vehicle_id}"


def ring(vehicle_id: int) -> None:
    """For every command given to a vehicle: ring its doorbell when the command is
    committed (a ring before the commit would send the vehicle to read old news)."""
    send_on_commit(vehicle_group(vehicle_id), RING)


async def wait_for_command(vehicle_id: int, known_revision: int | None) -> int:
    """The vehicle's command revision once it differs from `known_revision`, or
    after WAIT_S (the same one). It listens before it reads, so a command
    committed in between is never missed."""
    layer = get_channel_layer()
    if layer is None:
        return await _revision(vehicle_id)
    channel = await layer.new_channel()
    group = vehicle_group(vehicle_id)
    await layer.group_add(group, channel)
    try:
        revision = await _revision(vehicle_id)
        if revision != known_revision:
            return revision
        try:
            await asyncio.wait_for(layer.receive(channel), WAIT_S)
        except TimeoutError:
            return revision
        return await _revision(vehicle_id)
    finally:
        await layer.group_discard(group, channel)


@sync_to_async
def _revision(vehicle_id: int) -> int:
    return Vehicle.objects.filter(pk=vehicle_id).values_list("revision", flat=True).get()
