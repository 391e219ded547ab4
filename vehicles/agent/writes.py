"""A report's writes: its samples and the vehicle's reported state, in as few
statements as the database allows (hand-written SQL, fleet/rows.py says why).

PostgreSQL takes both in one statement, the samples' INSERT in a WITH of the
vehicle's UPDATE: one execution and round trip instead of two. Several samples go as
one array a column, so the server plans the INSERT and finds the month's partition
once per report, not once per sample. SQLite runs in the process: its two
statements cost no round trip, and its driver's executemany is the fast way in.
"""

from __future__ import annotations

import orjson
from django.db import models

from fleet.rows import default_db, hot, time_adapter
from vehicles.models import REPORTED, TelemetrySample, Vehicle

SAMPLES = TelemetrySample._meta.db_table
SAMPLE_COLUMNS = (
    "vehicle_id",
    "boot_id",
    "seq",
    "t",
    "lat",
    "lon",
    "heading",
    "speed",
    "battery",
    "state",
    "extras",
)
_COLUMNS = ", ".join(SAMPLE_COLUMNS)
# A re-sent sample hits the unique (vehicle, boot_id, seq) and is skipped.
INSERT_SAMPLE = (
    f"INSERT INTO {SAMPLES} ({_COLUMNS}) VALUES ({', '.join(['%s'] * len(SAMPLE_COLUMNS))})"
    " ON CONFLICT DO NOTHING"
)
_ARRAYS = ("bigint", "text", "bigint", "timestamptz", *["float8"] * 5, "text", "text")
INSERT_SAMPLE_ARRAYS = (
    f"INSERT INTO {SAMPLES} ({_COLUMNS})"
    f" SELECT {', '.join(SAMPLE_COLUMNS[:-1])}, extras::jsonb"
    f" FROM unnest({', '.join(f'%s::{kind}[]' for kind in _ARRAYS)}) AS s ({_COLUMNS})"
    " ON CONFLICT DO NOTHING"
)
UPDATE_REPORTED = (
    f"UPDATE {Vehicle._meta.db_table} SET "
    + ", ".join(f"{name} = %s" for name in REPORTED)
    + " WHERE id = %s"
)
# PostgreSQL runs a WITH's INSERT whether or not the statement reads it.
WITH_ONE_SAMPLE = f"WITH stored AS ({INSERT_SAMPLE}) {UPDATE_REPORTED}"
WITH_SAMPLES = f"WITH stored AS ({INSERT_SAMPLE_ARRAYS}) {UPDATE_REPORTED}"

_FIELDS = {f.name: f for f in Vehicle._meta.concrete_fields}
# How each reported column goes to the driver: as the field's get_db_prep_save would
# make it, without the per-field calls (they were half of the UPDATE's cost, py-spy).
_TIMES = [isinstance(_FIELDS[name], models.DateTimeField) for name in REPORTED]
_JSON = [isinstance(_FIELDS[name], models.JSONField) for name in REPORTED]


def save(vehicle: Vehicle, samples: list[list]) -> None:
    """The report's samples (store.sample_rows: the columns after vehicle_id) and the
    vehicle's reported columns as they are on `vehicle` now."""
    reported = [*_reported_values(vehicle), vehicle.id]
    if default_db().vendor != "postgresql":
        if samples:
            hot(INSERT_SAMPLE, [[vehicle.id, *row] for row in samples], many=True)
        hot(UPDATE_REPORTED, reported)
    elif not samples:
        hot(UPDATE_REPORTED, reported)
    elif len(samples) == 1:
        hot(WITH_ONE_SAMPLE, [vehicle.id, *samples[0], *reported])
    else:
        columns = [list(column) for column in zip(*samples, strict=True)]
        hot(WITH_SAMPLES, [[vehicle.id] * len(samples), *columns, *reported])


def _reported_values(vehicle: Vehicle) -> list:
    adapt_time = time_adapter(default_db())
    values = []
    for name, is_time, is_json in zip(REPORTED, _TIMES, _JSON, strict=True):
        value = getattr(vehicle, name)
        if value is not None and is_time:
            value = adapt_time(value)
        elif value is not None and is_json:
            value = orjson.dumps(value).decode()
        values.append(value)
    return values
