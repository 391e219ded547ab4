"""Where Go to field and Go to charging station drive.

A farm's own route for the purpose is used when it has one; otherwise a plain
route is built from what is known: the robot's position, the field's entry or
exit point, and the station.
"""

from shapely.geometry import Point

from fleet.models import Field, Place, PlaceKind
from fleet.shapes import polygon_from_geojson
from tasks.models import Purpose, Route
from vehicles.models import Vehicle


def route_to_field(vehicle: Vehicle, field: Field) -> list[list[float]]:
    route = Route.objects.filter(
        farm_id=field.farm_id, purpose=Purpose.TO_FIELD, field=field
    ).first()
    if route is not None:
        return route.points
    target = field.entry() or field.centre()
    return _from_vehicle(vehicle) + [list(target)]


def route_to_station(vehicle: Vehicle, station_at: tuple[float, float]) -> list[list[float]]:
    """The field's exit first (as in the paper), then the station."""
    points = _from_vehicle(vehicle)
    field = field_under(vehicle)
    field_exit = field.exit() if field is not None else None
    if field_exit is not None:
        points.append(list(field_exit))
    route = Route.objects.filter(
        farm_id=vehicle.farm_id, purpose=Purpose.TO_CHARGING_STATION
    ).first()
    if route is not None:
        points.extend(route.points)
    if not points or points[-1] != list(station_at):
        points.append(list(station_at))
    return points


def station_position(station: Vehicle) -> tuple[float, float] | None:
    if station.lat is not None and station.lon is not None:
        return station.lat, station.lon
    place = Place.objects.filter(farm_id=station.farm_id, kind=PlaceKind.CHARGING_STATION).first()
    return (place.lat, place.lon) if place else None


def field_under(vehicle: Vehicle) -> Field | None:
    if vehicle.lat is None:
        return None
    here = Point(vehicle.lon, vehicle.lat)
    for field in Field.objects.filter(farm_id=vehicle.farm_id):
        if polygon_from_geojson(field.boundary).covers(here):
            return field
    return None


def _from_vehicle(vehicle: Vehicle) -> list[list[float]]:
    if vehicle.lat is None or vehicle.lon is None:
        return []
    return [[vehicle.lat, vehicle.lon]]
