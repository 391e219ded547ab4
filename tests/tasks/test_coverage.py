import math

import pytest
from shapely.geometry import LineString, Polygon

from agents.geo import UtmFrame
from tasks.coverage import headland_turn, plan_coverage

FRAME = UtmFrame.around(60.87, 10.61)
ORIGIN = FRAME.to_xy(60.87, 10.61)


def field_of(corners, holes=()):
    """A field drawn in metres east/north of a point at Apelsvoll, as (lon, lat)."""

    def lonlat(ring):
        return [FRAME.to_latlon(ORIGIN[0] + x, ORIGIN[1] + y)[::-1] for x, y in ring]

    return Polygon(lonlat(corners), [lonlat(h) for h in holes])


CONVEX = field_of([(0, 0), (300, -20), (340, 180), (40, 230)])
L_WITH_HOLE = field_of(
    [(0, 0), (300, 0), (300, 120), (120, 120), (120, 260), (0, 260)],
    holes=[[(40, 40), (80, 40), (80, 70), (40, 70)]],
)


def lonlat_line(points):
    return LineString([(lon, lat) for lat, lon in points])


@pytest.mark.parametrize("field", [CONVEX, L_WITH_HOLE], ids=["convex", "L with a hole"])
@pytest.mark.parametrize("angle", [None, 0.0, 37.0])
def test_a_12_m_boom_covers_at_least_97_percent_and_no_swath_leaves_the_field(field, angle):
    plan = plan_coverage(field, 12.0, 12.0, 6.0, angle_deg=angle)

    assert plan.coverage_pct >= 97.0
    for ends in plan.swaths:
        assert field.covers(lonlat_line(ends))
    assert field.buffer(1e-7).covers(lonlat_line(plan.points))
    assert plan.warnings == []


def test_no_swath_crosses_the_hole():
    hole = Polygon(L_WITH_HOLE.interiors[0])

    plan = plan_coverage(L_WITH_HOLE, 12.0, 12.0, 6.0)

    assert not any(lonlat_line(ends).crosses(hole) for ends in plan.swaths)
    assert not lonlat_line(plan.points).crosses(hole)


def test_the_route_length_adds_up_its_swaths_and_turns():
    plan = plan_coverage(CONVEX, 12.0, 12.0, 6.0)
    swath_m = sum(lonlat_line(ends).length for ends in plan.swaths)

    assert plan.length_m > swath_m
    # 300 m x 220 m less a 12 m headland is about 5.3 ha: 5.3 ha / 12 m = 4.4 km of swaths
    assert 4_000 < plan.length_m < 7_000


def test_a_long_field_is_worked_along_its_length():
    long_field = field_of([(0, 0), (400, 0), (400, 100), (0, 100)])

    plan = plan_coverage(long_field, 12.0, 12.0, 6.0)

    assert plan.angle_deg == pytest.approx(90.0, abs=2)  # east-west swaths
    assert plan.swath_count == 7  # 76 m of inner width / 12 m


def test_a_chosen_angle_is_kept():
    assert plan_coverage(CONVEX, 12.0, 12.0, 6.0, angle_deg=37.0).angle_deg == 37.0


def test_a_leader_with_one_follower_plans_passes_twice_as_wide():
    alone = plan_coverage(CONVEX, 12.0, 20.0, 6.0, angle_deg=0.0)
    with_follower = plan_coverage(CONVEX, 12.0, 20.0, 6.0, angle_deg=0.0, followers=1)

    assert with_follower.formation_width_m == 24.0
    assert with_follower.leader_offset_m == 6.0
    assert with_follower.swath_count <= alone.swath_count / 2 + 1
    assert with_follower.coverage_pct >= 97.0


def test_progress_is_reported_up_to_one():
    seen = []

    plan_coverage(CONVEX, 12.0, 12.0, 6.0, on_progress=seen.append)

    assert seen == sorted(seen) and seen[-1] == 1.0


def test_a_headland_too_narrow_for_the_turns_is_a_warning():
    plan = plan_coverage(CONVEX, 12.0, 3.0, 8.0, angle_deg=0.0)

    assert any("headland is only 3 m wide" in w for w in plan.warnings)


def test_a_headland_wider_than_the_field_is_refused():
    with pytest.raises(ValueError, match="leaves nothing of the field to work"):
        plan_coverage(field_of([(0, 0), (40, 0), (40, 40), (0, 40)]), 12.0, 25.0, 6.0)


def curvatures(points):
    """Heading change per metre along a polyline."""
    out = []
    for a, b, c in zip(points, points[1:], points[2:], strict=False):
        h1 = math.atan2(b[1] - a[1], b[0] - a[0])
        h2 = math.atan2(c[1] - b[1], c[0] - b[0])
        turn = abs(math.atan2(math.sin(h2 - h1), math.cos(h2 - h1)))
        out.append(turn / ((math.dist(a, b) + math.dist(b, c)) / 2))
    return out


@pytest.mark.parametrize("spacing_m", [4.0, 12.0, 20.0], ids=["bulb", "semicircle", "U"])
def test_a_headland_turn_is_drivable_at_the_turning_radius(spacing_m):
    radius = 6.0

    turn = headland_turn((100.0, 0.0), 1, spacing_m, radius)

    assert max(curvatures(turn)) <= 1.02 / radius
    assert turn[0] == pytest.approx((100.0, 0.0))
    assert turn[-1] == pytest.approx((100.0, spacing_m), abs=1e-9)
    # It leaves heading +x and arrives heading -x, onto the next swath.
    assert turn[1][0] > turn[0][0] and turn[-2][0] > turn[-1][0]


def test_the_work_starts_at_the_swath_end_nearest_the_fields_entry():
    entry = FRAME.to_latlon(ORIGIN[0] + 330, ORIGIN[1] + 200)  # by the north-east corner

    plan = plan_coverage(CONVEX, 12.0, 12.0, 6.0, angle_deg=0.0, start_latlon=entry)

    ends = [end for swath in plan.swaths for end in swath]
    nearest = min(ends, key=lambda end: math.dist(end, entry))
    assert plan.points[0] == pytest.approx(nearest, abs=1e-6)
