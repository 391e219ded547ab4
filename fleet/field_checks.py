"""What a farmer should hear before saving a field's corners: whether it keeps inside
the farm's fence, and which fields it overlaps, by how much. Warnings, not refusals:
a fence drawn roughly, or two fields that share a headland, are the farmer's call."""

from fleet.models import Farm
from fleet.shapes import geodesic_area_m2, polygon_from_geojson

HECTARE_M2 = 10_000.0
# Slivers from corners tapped a little off the neighbour's are not worth a warning.
OVERLAP_WORTH_M2 = 1.0


def field_warnings(farm: Farm, boundary: dict, *, except_field: int | None = None) -> dict:
    """{"area_ha", "outside_fence_ha" (None without a fence), "overlaps": [{id, name, area_ha}]}.

    ValueError (saying what is wrong) when `boundary` is no polygon."""
    shape = polygon_from_geojson(boundary)
    outside = None
    if farm.boundary:
        fence = polygon_from_geojson(farm.boundary)
        outside = geodesic_area_m2(shape.difference(fence)) / HECTARE_M2
    overlaps = []
    others = farm.fields.all() if except_field is None else farm.fields.exclude(pk=except_field)
    for other in others.only("id", "name", "boundary"):
        try:
            shared = shape.intersection(polygon_from_geojson(other.boundary))
        except ValueError:
            continue  # an old field with a broken boundary: nothing to compare
        area_m2 = geodesic_area_m2(shared) if not shared.is_empty else 0.0
        if area_m2 >= OVERLAP_WORTH_M2:
            overlaps.append({"id": other.id, "name": other.name, "area_ha": area_m2 / HECTARE_M2})
    return {
        "area_ha": geodesic_area_m2(shape) / HECTARE_M2,
        "outside_fence_ha": outside,
        "overlaps": overlaps,
    }
