"""A vehicle's recorded track over a time range, thinned for the map."""

from datetime import datetime

import numpy as np
from shapely import LineString

from vehicles.models import TelemetrySample, Vehicle, iso_ms

# About 0.2 m in degrees of latitude: finer than the map can draw at field zoom.
SIMPLIFY_START_DEG = 2e-6


# Times of the kept samples are fetched by id in chunks below SQLite's parameter limit.
ID_CHUNK = 900


def track(vehicle: Vehicle, start: datetime | None, end: datetime | None,
          max_points: int = 5000) -> list[dict]:
    """At most `max_points` points (lat, lon, t), the shape kept by simplification."""
    samples = TelemetrySample.objects.for_track(vehicle, start, end)
    # Positions only: turning every row's time into a datetime was half the cost
    # of a day at 10 Hz (bench/track.py); only the kept points need their time.
    rows = np.array(samples.values_list("id", "lon", "lat"), dtype=np.float64).reshape(-1, 3)
    if len(rows) <= max_points:
        return [{"t": iso_ms(t), "lat": lat, "lon": lon}
                for t, lat, lon in samples.values_list("t", "lat", "lon")]
    kept = rows[_simplified_indexes(rows[:, 1:], max_points)]
    ids = kept[:, 0].astype(np.int64).tolist()
    times = {}
    for first in range(0, len(ids), ID_CHUNK):
        chunk = ids[first:first + ID_CHUNK]
        times.update(TelemetrySample.objects.filter(id__in=chunk).values_list("id", "t"))
    return [{"t": iso_ms(times[i]), "lat": lat, "lon": lon}
            for i, (_, lon, lat) in zip(ids, kept.tolist(), strict=True)]


def _simplified_indexes(coords: np.ndarray, max_points: int) -> np.ndarray:
    line = LineString(coords)
    tolerance = SIMPLIFY_START_DEG
    while True:
        simple = np.asarray(line.simplify(tolerance, preserve_topology=False).coords)
        if len(simple) <= max_points:
            break
        tolerance *= 2
    # Map the kept coordinates back to their samples (simplify keeps original
    # vertices): the last sample at each coordinate, as a dict would, but sorted
    # in numpy rather than hashed tuple by tuple (seconds for a day at 10 Hz).
    points = coords[:, 0] + 1j * coords[:, 1]
    unique, first_from_end = np.unique(points[::-1], return_index=True)
    last_index = len(points) - 1 - first_from_end
    found = np.searchsorted(unique, simple[:, 0] + 1j * simple[:, 1])
    return np.unique(last_index[found])
