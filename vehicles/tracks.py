"""A vehicle's recorded track over a time range, thinned for the map."""

from datetime import datetime

import numpy as np
from shapely import LineString

from vehicles.models import TelemetrySample, Vehicle, iso_ms

# About 0.2 m in degrees of latitude: finer than the map can draw at field zoom.
SIMPLIFY_START_DEG = 2e-6


def track(vehicle: Vehicle, start: datetime | None, end: datetime | None,
          max_points: int = 5000) -> list[dict]:
    """At most `max_points` points (lat, lon, t), the shape kept by simplification."""
    rows = list(TelemetrySample.objects.for_track(vehicle, start, end)
                .values_list("t", "lat", "lon"))
    if len(rows) <= max_points:
        return [{"t": iso_ms(t), "lat": lat, "lon": lon} for t, lat, lon in rows]
    keep = _simplified_indexes(np.array([[lon, lat] for _, lat, lon in rows]), max_points)
    return [{"t": iso_ms(rows[i][0]), "lat": rows[i][1], "lon": rows[i][2]} for i in keep]


def _simplified_indexes(coords: np.ndarray, max_points: int) -> list[int]:
    tolerance = SIMPLIFY_START_DEG
    while True:
        simple = np.asarray(LineString(coords).simplify(tolerance, preserve_topology=False).coords)
        if len(simple) <= max_points:
            break
        tolerance *= 2
    # Map the kept coordinates back to their samples (simplify keeps original vertices).
    index_of = {tuple(c): i for i, c in enumerate(map(tuple, coords))}
    return sorted({index_of[tuple(c)] for c in simple})
