"""PostgreSQL: the migration that partitions telemetry by month, and retention dropping months.

On a throwaway cluster of this test's own (initdb/pg_ctl on a free port, as the
fault tests do), never the machine's PostgreSQL. Each step runs in a subprocess
with DATABASE_URL pointing there: Django's settings are read once per process.
Skips when initdb or pg_ctl is missing, unless FLEET_REQUIRE_SERVICES=1.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.integration.test_faults_redis_postgres import Postgres

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.integration]

# Samples of a vehicle in three months (August, October, December 2026), written
# before the migration, through the ORM's models as they were then (later migrations
# add columns the current models would write).
BEFORE = """
from datetime import UTC, datetime
from django.db import connection
from django.db.migrations.loader import MigrationLoader
apps = MigrationLoader(connection).project_state(
    ("vehicles", "0005_event_kind_samples_set_aside")).apps
from fleet.models import Farm  # its save() fills in the UTM zone; its columns are the same
Vehicle = apps.get_model("vehicles", "Vehicle")
TelemetrySample = apps.get_model("vehicles", "TelemetrySample")
farm = Farm.objects.create(name="Test farm", slug="test", lat=60.87, lon=10.61)
robot = Vehicle.objects.create(farm_id=farm.id, name="Robot", kind="robot_tractor")
for n, month in enumerate([8, 10, 12]):
    for k in range(5):
        TelemetrySample.objects.create(vehicle=robot, boot_id="boot-before", seq=10 * n + k,
            t=datetime(2026, month, 10, 12, 0, k, tzinfo=UTC), lat=60.0, lon=10.0, state="idle")
print(robot.id)
"""

AFTER = """
from datetime import UTC, datetime
from django.db import connection
from vehicles import partitions, retention
from vehicles.agent import writes
from vehicles.models import TelemetrySample, Vehicle
robot = Vehicle.objects.get(name="Robot")
assert partitions.is_partitioned()
ids = sorted(TelemetrySample.objects.values_list("id", flat=True))
assert ids == list(range(1, 16)), ids
# The report path's writes: a new id after the old ones; a re-sent sample skipped.
row = ["boot-before", 0, datetime(2026, 8, 10, 12, 0, 0, tzinfo=UTC),
       60.0, 10.0, None, None, None, "idle", None]
new = ["boot-after", 1, datetime(2026, 12, 11, 8, 0, 0, tzinfo=UTC),
       60.0, 10.0, None, None, None, "idle", '{"note": "json text"}']
writes.save(robot, [row, new])
writes.save(robot, [row])
assert TelemetrySample.objects.count() == 16
latest = TelemetrySample.objects.get(boot_id="boot-after")
assert latest.id > 15 and latest.extras == {"note": "json text"}, (latest.id, latest.extras)
months = partitions.months()
assert months[0].isoformat() == "2026-08-01", months
# A sample for a month without a partition lands in the default one; making the
# month moves it there.
far = TelemetrySample.objects.create(vehicle=robot, boot_id="boot-far", seq=1,
    t=datetime(2031, 1, 5, tzinfo=UTC), state="idle")
partitions.add_month(partitions.month_start(far.t))
with connection.cursor() as cursor:
    cursor.execute(f"SELECT count(*) FROM {partitions.DEFAULT}")
    assert cursor.fetchone()[0] == 0
    cursor.execute("SELECT count(*) FROM vehicles_telemetrysample_y2031m01")
    assert cursor.fetchone()[0] == 1
far.delete()
# Keep two months before December 2026: August goes whole, October and December stay.
print(retention.drop_old_months(datetime(2026, 12, 15, tzinfo=UTC)))
assert not TelemetrySample.objects.filter(t__month=8).exists()
assert TelemetrySample.objects.filter(t__month=10).count() == 5
assert TelemetrySample.objects.filter(t__month=12).count() == 6
assert partitions.partition_name(partitions.month_start(datetime(2026, 8, 1))) not in str(
    partitions.months())
print("ok")
"""


@pytest.fixture
def cluster() -> Iterator[Postgres]:
    pg = Postgres()
    try:
        pg.create()
        yield pg
    finally:
        pg.discard()


def django(url: str, *argv: str, months: int = 0) -> str:
    env = os.environ | {
        "DATABASE_URL": url,
        "FLEET_PROFILE": "dev",
        "DJANGO_SETTINGS_MODULE": "fleet.settings",
        "TELEMETRY_KEEP_MONTHS": str(months),
        "MAX_SAMPLE_AGE_DAYS": "30",
    }
    env.pop("REDIS_URL", None)
    done = subprocess.run(
        [sys.executable, *argv], cwd=REPO, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_an_existing_database_is_partitioned_by_month_and_old_months_are_dropped_whole(cluster):
    django(cluster.url, "manage.py", "migrate", "vehicles", "0005", "-v0")
    django(cluster.url, "manage.py", "shell", "-c", BEFORE)
    assert cluster.sql("SELECT count(*) FROM pg_partitioned_table") == [(0,)]

    django(cluster.url, "manage.py", "migrate", "-v0")

    assert cluster.sql("SELECT count(*) FROM vehicles_telemetrysample") == [(15,)]
    output = django(cluster.url, "manage.py", "shell", "-c", AFTER, months=2)
    assert output.split()[-2:] == ["5", "ok"]  # August's 5 samples and the empty September
