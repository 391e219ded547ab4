"""A saved field's entry and exit points, moved through PATCH /api/v1/fields/<id>/: a point
must lie in the field or within 20 m of its edge, or the robot sent there drives off it."""

import pytest

from fleet.models import Field
from fleet.shapes import metres_outside, polygon_from_geojson
from tests.conftest import FARM_A_LAT, FARM_A_LON, square

# Storåker (tests/conftest.py) spans 0.002° north to south (222 m) and east to west
# (108 m here); its south edge lies at FARM_A_LAT + 0.002.
SOUTH_EDGE = FARM_A_LAT + 0.002
METRE_LAT = 1 / 111_200  # degrees of latitude in a metre


def patch(world, body, user=None):
    client = world.client(user or world.operator)
    return client.patch(f"/api/v1/fields/{world.field.id}/", body, format="json")


def stored(world) -> tuple:
    field = Field.objects.get(pk=world.field.pk)
    return field.entry_lat, field.entry_lon, field.exit_lat, field.exit_lon, field.boundary


@pytest.mark.parametrize("who", ["operator", "owner"])
def test_an_operator_or_owner_moves_entry_and_exit_alone(world, who):
    inside = (FARM_A_LAT + 0.003, FARM_A_LON - 0.0005)
    just_off = (SOUTH_EDGE - 15 * METRE_LAT, FARM_A_LON + 0.0005)  # a tap beside the gate
    body = {"entry_lat": inside[0], "entry_lon": inside[1]}
    body |= {"exit_lat": just_off[0], "exit_lon": just_off[1]}
    answer = patch(world, body, user=getattr(world, who))
    assert answer.status_code == 200, answer.json()
    assert stored(world)[:4] == pytest.approx((*inside, *just_off))
    assert answer.json()["entry_lat"] == pytest.approx(inside[0])


def test_corners_and_points_are_saved_together(world):
    moved = square(FARM_A_LAT - 0.004, FARM_A_LON)  # south of the yard, away from the old points
    body = {"boundary": moved, "entry_lat": FARM_A_LAT - 0.005, "entry_lon": FARM_A_LON}
    body |= {"exit_lat": FARM_A_LAT - 0.003, "exit_lon": FARM_A_LON}
    answer = patch(world, body)
    assert answer.status_code == 200, answer.json()
    assert stored(world) == (FARM_A_LAT - 0.005, FARM_A_LON, FARM_A_LAT - 0.003, FARM_A_LON, moved)


@pytest.mark.parametrize("prefix", ["entry", "exit"])
def test_a_point_too_far_from_the_field_is_refused_with_the_distance(world, prefix):
    before = stored(world)
    far = {f"{prefix}_lat": SOUTH_EDGE - 30 * METRE_LAT, f"{prefix}_lon": FARM_A_LON}
    other = "exit" if prefix == "entry" else "entry"
    fine = {f"{other}_lat": FARM_A_LAT + 0.003, f"{other}_lon": FARM_A_LON}
    answer = patch(world, far | fine)
    assert answer.status_code == 400
    assert answer.json()["field"] == f"{prefix}_lat"
    assert answer.json()["error"] == (
        f"{prefix}_lat: 30 m outside the field; an {prefix} point must lie in the field "
        "or within 20 m of its edge"
    )
    assert stored(world) == before, "the good point in the same request is not stored either"


def test_corners_moved_away_from_the_entry_point_are_refused(world):
    before = stored(world)
    answer = patch(world, {"boundary": square(FARM_A_LAT - 0.004, FARM_A_LON)})
    assert answer.status_code == 400
    assert answer.json()["field"] == "entry_lat"
    assert "m outside the field" in answer.json()["error"]
    assert stored(world) == before


@pytest.mark.parametrize(
    ("body", "named", "says"),
    [
        ({"entry_lat": FARM_A_LAT + 0.003}, "entry_lat", "give both latitude and longitude"),
        ({"exit_lon": FARM_A_LON}, "exit_lat", "give both latitude and longitude"),
        ({"entry_lat": 91.0, "entry_lon": FARM_A_LON}, "entry_lat", "within -90..90"),
        ({"exit_lat": FARM_A_LAT, "exit_lon": -181.0}, "exit_lon", "within -180..180"),
        ({"entry_lat": "north", "entry_lon": FARM_A_LON}, "entry_lat", "valid number"),
    ],
)
def test_a_bad_point_is_a_400_naming_the_coordinate(world, body, named, says):
    before = stored(world)
    answer = patch(world, body)
    assert answer.status_code == 400
    assert answer.json()["field"] == named
    assert says in answer.json()["error"]
    assert stored(world) == before


def test_both_coordinates_cleared_leave_the_field_without_an_entry(world):
    answer = patch(world, {"entry_lat": None, "entry_lon": None})
    assert answer.status_code == 200
    assert stored(world)[:2] == (None, None)


def test_a_viewer_may_not_move_a_point_and_another_farm_cannot_see_the_field(world):
    before = stored(world)
    body = {"entry_lat": FARM_A_LAT + 0.003, "entry_lon": FARM_A_LON}
    assert patch(world, body, user=world.viewer).status_code == 403
    assert patch(world, body, user=world.outsider).status_code == 404
    assert stored(world) == before


def test_a_new_field_with_its_entry_far_off_is_refused(world):
    body = {"farm": "farm-a", "name": "Nyåker", "boundary": square(FARM_A_LAT - 0.004, FARM_A_LON)}
    body |= {"entry_lat": FARM_A_LAT, "entry_lon": FARM_A_LON}  # the yard, 330 m away
    answer = world.client(world.operator).post("/api/v1/fields/", body, format="json")
    assert answer.status_code == 400 and answer.json()["field"] == "entry_lat"
    assert not Field.objects.filter(name="Nyåker").exists()


@pytest.mark.parametrize(
    ("lat", "lon", "metres"),
    [
        (60.87, 10.61, 0.0),  # the middle
        (60.869, 10.61, 0.0),  # on the south edge
        (60.8711, 10.61, 11.1),  # 0.0001° north of the north edge
        (60.87, 10.6085, 27.2),  # 0.0005° west of the west edge, at 61° north
        (-60.87, -169.39, 20_003_820),  # the far side of the earth
        (90.0, 0.0, 3_250_846),  # the pole, where no UTM zone reaches
    ],
)
def test_how_far_a_point_lies_outside_a_field(lat, lon, metres):
    field = polygon_from_geojson(square(60.87, 10.61))
    assert metres_outside(field, lat, lon) == pytest.approx(metres, abs=0.1, rel=1e-3)
