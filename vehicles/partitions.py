"""PostgreSQL: telemetry in one partition per month, so a season is dropped, not deleted.

A season of 20 vehicles is tens of millions of samples; deleting a month of them
row by row takes long, bloats the table and holds up the vacuum, while dropping
a month's partition takes milliseconds. SQLite (the embedded default, a farm's
few vehicles) keeps its one table and deletes.

The parent table `vehicles_telemetrysample` is partitioned by range of `t`:
`vehicles_telemetrysample_y2026m12` holds December 2026 (UTC), and a default
partition takes a sample no month exists for yet (none should: the months from
MAX_SAMPLE_AGE_DAYS back to MONTHS_AHEAD ahead are made by the migration and by
the nightly retention job; a month made later takes its rows out of the default).

PostgreSQL wants the partition key in every unique constraint: the primary key
is (id, t) and "a sample once" is (vehicle, boot_id, seq, t). A re-sent sample
carries the same time, so it is still skipped. Django still sees `id` as the
primary key; it stays unique, from one sequence.
"""

from __future__ import annotations

from datetime import UTC, date, datetime, timedelta

from django.conf import settings
from django.db import connection, transaction

TABLE = "vehicles_telemetrysample"
DEFAULT = f"{TABLE}_default"
MONTHS_AHEAD = 3
COLUMNS = "id, vehicle_id, boot_id, seq, t, lat, lon, heading, speed, battery, state, extras"


def month_start(moment: datetime | date) -> date:
    return date(moment.year, moment.month, 1)


def next_month(month: date) -> date:
    return date(month.year + month.month // 12, month.month % 12 + 1, 1)


def partition_name(month: date) -> str:
    return f"{TABLE}_y{month.year:04d}m{month.month:02d}"


def _bound(month: date) -> str:
    return datetime(month.year, month.month, 1, tzinfo=UTC).isoformat()


def is_partitioned() -> bool:
    if connection.vendor != "postgresql":
        return False
    with connection.cursor() as cursor:
        cursor.execute(
            "SELECT 1 FROM pg_partitioned_table p JOIN pg_class c ON c.oid = p.partrelid"
            " WHERE c.relname = %s AND c.relnamespace = 'public'::regnamespace",
            [TABLE],
        )
        return cursor.fetchone() is not None


def months() -> list[date]:
    """The months that have a partition, oldest first."""
    with connection.cursor() as cursor:
        cursor.execute(
            "SELECT c.relname FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid"
            " JOIN pg_class p ON p.oid = i.inhparent WHERE p.relname = %s",
            [TABLE],
        )
        names = [row[0] for row in cursor.fetchall()]
    found = []
    for name in names:
        tail = name.removeprefix(f"{TABLE}_y")
        if tail != name and len(tail) == 7 and tail[4] == "m":
            found.append(date(int(tail[:4]), int(tail[5:]), 1))
    return sorted(found)


def ensure_months(now: datetime | None = None) -> list[date]:
    """Every month a sample may be accepted for has its partition (from
    MAX_SAMPLE_AGE_DAYS back to MONTHS_AHEAD ahead); the months made."""
    now = now or datetime.now(UTC)
    month = month_start(now - timedelta(days=settings.MAX_SAMPLE_AGE_DAYS))
    last = month_start(now)
    for _ in range(MONTHS_AHEAD):
        last = next_month(last)
    have, made = set(months()), []
    while month <= last:
        if month not in have:
            add_month(month)
            made.append(month)
        month = next_month(month)
    return made


def add_month(month: date) -> None:
    """A month's partition, with the rows of that month the default partition holds
    moved into it (attaching a range the default already holds rows of would fail)."""
    name, start, end = partition_name(month), _bound(month), _bound(next_month(month))
    with transaction.atomic(), connection.cursor() as cursor:
        cursor.execute(
            f"CREATE TABLE {name} (LIKE {TABLE} INCLUDING DEFAULTS INCLUDING CONSTRAINTS)"
        )
        cursor.execute(
            f"WITH moved AS (DELETE FROM {DEFAULT} WHERE t >= %s AND t < %s RETURNING *)"
            f" INSERT INTO {name} ({COLUMNS}) SELECT {COLUMNS} FROM moved",
            [start, end],
        )
        cursor.execute(
            f"ALTER TABLE {TABLE} ATTACH PARTITION {name} FOR VALUES FROM (%s) TO (%s)",
            [start, end],
        )


def drop_months_before(cutoff: date) -> int:
    """Drop every month's partition that ends on or before `cutoff`, a whole month at
    once whatever its size, and the default partition's samples before it (a month
    that had no partition yet); the samples removed."""
    removed = 0
    with connection.cursor() as cursor:
        for month in months():
            if next_month(month) <= cutoff:
                name = partition_name(month)
                cursor.execute(f"SELECT count(*) FROM {name}")
                removed += cursor.fetchone()[0]
                cursor.execute(f"DROP TABLE {name}")
        cursor.execute(f"DELETE FROM {DEFAULT} WHERE t < %s", [_bound(cutoff)])
        removed += cursor.rowcount
    return removed


# --- the migration ----------------------------------------------------------------------


def partition_table(apps=None, schema_editor=None) -> None:
    """vehicles/migrations/0006: the plain table becomes the partitioned one, its rows
    and ids kept. PostgreSQL only; runs in the migration's transaction, so a failure
    leaves the table as it was."""
    if connection.vendor != "postgresql" or is_partitioned():
        return
    new = f"{TABLE}_partitioned"
    with connection.cursor() as cursor:
        cursor.execute(
            f"CREATE TABLE {new} ("
            " id bigint NOT NULL, vehicle_id bigint NOT NULL, boot_id varchar(64) NOT NULL,"
            " seq bigint NOT NULL, t timestamp with time zone NOT NULL,"
            " lat double precision NULL, lon double precision NULL,"
            " heading double precision NULL, speed double precision NULL,"
            " battery double precision NULL, state varchar(32) NOT NULL, extras jsonb NULL"
            ") PARTITION BY RANGE (t)"
        )
        cursor.execute(f"CREATE TABLE {DEFAULT} PARTITION OF {new} DEFAULT")
        cursor.execute(f"SELECT min(t), max(t), coalesce(max(id), 0) FROM {TABLE}")
        oldest, newest, top_id = cursor.fetchone()
        now = datetime.now(UTC)
        month = month_start(min(oldest or now, now - timedelta(days=settings.MAX_SAMPLE_AGE_DAYS)))
        last = month_start(max(newest or now, now))
        for _ in range(MONTHS_AHEAD):
            last = next_month(last)
        while month <= last:
            cursor.execute(
                f"CREATE TABLE {partition_name(month)} PARTITION OF {new}"
                " FOR VALUES FROM (%s) TO (%s)",
                [_bound(month), _bound(next_month(month))],
            )
            month = next_month(month)
        cursor.execute(f"INSERT INTO {new} ({COLUMNS}) SELECT {COLUMNS} FROM {TABLE}")
        cursor.execute(f"DROP TABLE {TABLE}")  # its identity sequence goes with it
        cursor.execute(f"ALTER TABLE {new} RENAME TO {TABLE}")
        cursor.execute(f"CREATE SEQUENCE {TABLE}_id_seq OWNED BY {TABLE}.id")
        cursor.execute("SELECT setval(%s, %s, %s)", [f"{TABLE}_id_seq", max(top_id, 1), top_id > 0])
        cursor.execute(f"ALTER TABLE {TABLE} ALTER COLUMN id SET DEFAULT nextval('{TABLE}_id_seq')")
        # The indexes after the rows (faster than keeping them up row by row). The
        # track's (vehicle, t) also serves the foreign key's lookups: no index of its own.
        cursor.execute(f"ALTER TABLE {TABLE} ADD CONSTRAINT {TABLE}_pkey PRIMARY KEY (id, t)")
        cursor.execute(
            f"ALTER TABLE {TABLE} ADD CONSTRAINT sample_once UNIQUE (vehicle_id, boot_id, seq, t)"
        )
        cursor.execute(f"CREATE INDEX sample_track ON {TABLE} (vehicle_id, t)")
        cursor.execute(
            f"ALTER TABLE {TABLE} ADD CONSTRAINT {TABLE}_vehicle_id_fk FOREIGN KEY (vehicle_id)"
            " REFERENCES vehicles_vehicle (id) DEFERRABLE INITIALLY DEFERRED"
        )
