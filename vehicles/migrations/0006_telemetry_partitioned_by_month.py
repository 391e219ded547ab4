"""PostgreSQL: telemetry partitioned by month (vehicles/partitions.py says why and how).

SQLite keeps its table. The rows and their ids are kept: on an existing database
this copies the table once, so plan a few minutes per ten million samples."""

from django.db import migrations

from vehicles.partitions import partition_table


class Migration(migrations.Migration):
    dependencies = [
        ("vehicles", "0005_event_kind_samples_set_aside"),
    ]

    operations = [
        # Back to 0005 leaves the partitioned table: Django sees the same columns.
        migrations.RunPython(partition_table, migrations.RunPython.noop, elidable=False),
    ]
