"""The work records from stored samples (tasks.work.tracker): covered area, overlap,
distances, and samples that must never count twice."""

from datetime import UTC, datetime, timedelta

import pytest

from tasks.work import tracker
from tasks.work.models import WorkArea, WorkRecord, WorkSwath
from tests.tasks.work_drive import rows_drive, store

START = datetime(2026, 12, 18, 9, 0, tzinfo=UTC)
LATER = START + timedelta(hours=3)


@pytest.fixture(autouse=True)
def fresh_process():
    """Each test starts as a fresh server process would: nothing kept in memory."""
    tracker._rasters.clear()
    tracker._frames.clear()
    yield
    tracker._rasters.clear()


def run(until=LATER) -> int:
    return tracker.update_all(now=until)


def day_record(vehicle) -> WorkRecord:
    return WorkRecord.objects.get(vehicle=vehicle, kind="day")


def test_a_robot_on_rows_covers_the_field_once(world):
    world.robot.implement_width_m = 6.0
    world.robot.save()
    # With a receiver's noise (2 cm) the path bends at every sample: no wedge is left out.
    store(world.robot, rows_drive(world.field, 6.0, step_m=0.5, noise_m=0.02), START)
    run()
    record = day_record(world.robot)
    area = WorkArea.objects.get(field=world.field)
    field_m2 = world.field.area_ha * 10_000
    assert area.covered_m2 / field_m2 >= 0.97
    assert area.twice_m2 / field_m2 <= 0.03
    assert record.share_of_field >= 0.97
    assert record.overlap_ha / world.field.area_ha <= 0.03
    assert record.worked_area_ha == pytest.approx(area.covered_m2 / 10_000, rel=0.03)
    # The day's record is of the field: the turns outside it are no part of it.
    assert record.worked_distance_m == pytest.approx(record.distance_m)
    assert record.driver == "autonomous" and not record.working_inferred
    assert record.average_working_speed_mps == pytest.approx(2.5, rel=0.05)
    assert record.battery_used_pct > 0
    assert WorkSwath.objects.filter(vehicle=world.robot).exists()


def test_running_again_or_samples_sent_late_never_count_twice(world):
    points = rows_drive(world.field, 6.0, rows=4)
    end = store(world.robot, points, START)
    run()
    before = day_record(world.robot)
    run()  # nothing new
    # The same drive again under another boot, with times the tracker has read already,
    # and a second sample at the last moment: nothing of it is new.
    store(world.robot, points, START, boot="boot-2")
    store(world.robot, points[-1:], end - timedelta(seconds=0.2), boot="boot-3")
    run()
    after = day_record(world.robot)
    assert after.worked_m2 == before.worked_m2
    assert after.distance_m == before.distance_m
    area = WorkArea.objects.get(field=world.field)
    assert area.twice_m2 == 0


def test_the_area_carries_on_across_a_restart(world):
    points = rows_drive(world.field, 6.0, rows=6)
    half = len(points) // 2
    store(world.robot, points[:half], START)
    run(START + timedelta(seconds=half * 0.2 + 5))
    tracker._rasters.clear()  # the server restarted: the raster comes from the database
    store(world.robot, points[half:], START + timedelta(seconds=half * 0.2), seq0=half)
    run()
    split = day_record(world.robot)
    WorkRecord.objects.all().delete()
    WorkArea.objects.all().delete()
    tracker._rasters.clear()
    from tasks.work.models import WorkCursor

    WorkCursor.objects.all().delete()
    run()
    whole = day_record(world.robot)
    assert split.worked_m2 == pytest.approx(whole.worked_m2, rel=0.002)
    assert split.overlap_m2 == pytest.approx(whole.overlap_m2, abs=5.0)


def test_a_second_machine_on_the_same_strip_is_overlap(world):
    for vehicle in (world.robot, world.tractor):
        vehicle.implement_width_m = 6.0
        vehicle.save()
    store(world.robot, rows_drive(world.field, 6.0, rows=2), START)
    store(world.tractor, rows_drive(world.field, 6.0, rows=2), START + timedelta(hours=1))
    run()
    robot, tractor = day_record(world.robot), day_record(world.tractor)
    assert robot.overlap_m2 < 0.01 * robot.worked_m2
    assert tractor.overlap_m2 == pytest.approx(tractor.worked_m2, rel=0.01)
    area = WorkArea.objects.get(field=world.field)
    assert area.twice_m2 == pytest.approx(robot.worked_m2, rel=0.02)


def test_side_by_side_swaths_do_not_overlap(world):
    for vehicle in (world.robot, world.tractor):
        vehicle.implement_width_m = 6.0
        vehicle.save()
    # Rows away from the west edge, which runs a little askew in the UTM grid.
    store(world.tractor, rows_drive(world.field, 6.0, rows=2, first_row=2), START)
    store(world.robot, rows_drive(world.field, 6.0, rows=2, first_row=4), START)
    run()
    robot, tractor = day_record(world.robot), day_record(world.tractor)
    assert robot.worked_m2 == pytest.approx(tractor.worked_m2, rel=0.02)
    assert robot.overlap_m2 + tractor.overlap_m2 < 0.01 * robot.worked_m2


def test_working_is_inferred_for_a_vehicle_that_does_not_say(world):
    world.tractor.implement_width_m = 6.0
    world.tractor.save()
    store(
        world.tractor,
        rows_drive(world.field, 6.0, rows=4, first_row=2, report_working=False),
        START,
    )
    run()
    record = day_record(world.tractor)
    assert record.working_inferred
    assert record.driver == ""
    assert record.worked_distance_m > 0.9 * 4 * 222


def test_a_task_names_its_own_width_and_gets_a_record(world):
    from tasks.models import Task

    task = Task.objects.create(
        vehicle=world.robot,
        kind="follow_waypoints",
        params={"implement_width_m": 3.0},
        revision=1,
        expires_at=LATER,
    )
    store(world.robot, rows_drive(world.field, 6.0, rows=2), START, task_id=task.id)
    run()
    record = WorkRecord.objects.get(kind="task", task=task)
    assert record.implement_width_m == 3.0
    assert record.field == world.field
    # A 3 m swath down rows 6 m apart: half the strip.
    assert record.worked_area_ha == pytest.approx(day_record(world.robot).worked_area_ha)
    assert record.overlap_m2 == 0


def test_a_task_id_of_another_vehicle_is_not_its_record(world):
    from tasks.models import Task

    other = Task.objects.create(
        vehicle=world.robot_b, kind="follow_waypoints", revision=1, expires_at=LATER
    )
    store(world.robot, rows_drive(world.field, 6.0, rows=1), START, task_id=other.id)
    run()
    assert not WorkRecord.objects.filter(kind="task").exists()
    assert day_record(world.robot).worked_m2 > 0
