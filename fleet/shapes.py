"""GeoJSON polygons checked with shapely (lon, lat order, as GeoJSON has it)."""

from shapely.geometry import MultiPolygon, Polygon, shape
from shapely.validation import explain_validity


def polygon_from_geojson(geometry) -> Polygon | MultiPolygon:
    """The polygon of a GeoJSON geometry, or ValueError saying what is wrong."""
    if not isinstance(geometry, dict) or geometry.get("type") not in {"Polygon", "MultiPolygon"}:
        raise ValueError("boundary must be a GeoJSON Polygon or MultiPolygon")
    try:
        polygon = shape(geometry)
    except (KeyError, TypeError, ValueError, IndexError) as problem:
        raise ValueError(f"boundary is not a readable polygon: {problem}") from None
    if polygon.is_empty:
        raise ValueError("boundary is empty")
    minx, miny, maxx, maxy = polygon.bounds
    if not (-180 <= minx <= maxx <= 180 and -90 <= miny <= maxy <= 90):
        raise ValueError("boundary has coordinates outside longitude -180..180 / latitude -90..90")
    if not polygon.is_valid:
        raise ValueError(f"boundary is not a valid polygon: {explain_validity(polygon)}")
    return polygon
