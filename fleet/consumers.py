"""The live map's websocket: one group per farm, members only."""

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer

from fleet.live import farm_group
from fleet.models import Farm
from vehicles.models import Vehicle


class LiveConsumer(AsyncJsonWebsocketConsumer):
    async def connect(self):
        user = self.scope.get("user")
        slug = self.scope["url_route"]["kwargs"]["slug"]
        self.farm_id = await self._member_farm(user, slug)
        if self.farm_id is None:
            await self.close(code=4403)
            return
        self.group = farm_group(self.farm_id)
        await self.channel_layer.group_add(self.group, self.channel_name)
        await self.accept()
        await self.send_json({"type": "snapshot", "vehicles": await self._snapshot()})

    async def disconnect(self, code):
        if getattr(self, "group", None):
            await self.channel_layer.group_discard(self.group, self.channel_name)

    async def farm_message(self, message):
        await self.send_json({"type": message["kind"], **message["payload"]})

    @database_sync_to_async
    def _member_farm(self, user, slug: str) -> int | None:
        if user is None or not user.is_authenticated:
            return None
        return Farm.objects.filter(slug=slug, memberships__user=user).values_list(
            "id", flat=True).first()

    @database_sync_to_async
    def _snapshot(self) -> list[dict]:
        return [v.live_state() for v in Vehicle.objects.filter(farm_id=self.farm_id)]
