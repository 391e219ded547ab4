"""Rules that turn what a vehicle reports into Events the farmer hears about."""

from fleet.live import send_to_farm
from vehicles.models import Event, EventKind, Vehicle


def record(vehicle: Vehicle, kind: str, message: str) -> Event:
    event = Event.objects.create(farm_id=vehicle.farm_id, vehicle=vehicle, kind=kind,
                                 message=message)
    send_to_farm(vehicle.farm_id, "event", event.as_message())
    return event


def after_report(vehicle: Vehicle, was_online: bool, battery_before: float | None,
                 battery_low: float) -> None:
    """Events from one report: back online, battery low."""
    if not was_online and vehicle.last_seen is not None:
        record(vehicle, EventKind.ONLINE, f"{vehicle.name} is reporting again")
    battery = vehicle.battery
    if battery is not None and battery < battery_low and (
        battery_before is None or battery_before >= battery_low
    ):
        record(vehicle, EventKind.BATTERY_LOW, f"{vehicle.name} battery at {battery:.0f} %")
