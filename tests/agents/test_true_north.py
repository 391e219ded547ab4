"""True and grid north: one conversion at the edge, with pyproj's meridian convergence.

Receivers, ROS and the browser give true headings; control works in the UTM
grid. The expected values come from the projection itself (a step due north
projected into the grid), not from the convergence formula under test.
"""

import math

import pytest

from agents.geo import UtmFrame, compass_to_theta, wrap_angle

APELSVOLL = (60.8707, 10.6108)
WEST_NORWAY = (60.0, 4.0)  # zone 32 by Norway's exception, 5° west of its meridian


def grid_bearing_of_true_north(frame: UtmFrame, lat: float, lon: float) -> float:
    """Degrees clockwise from grid north, from two projected points 1 m apart."""
    x0, y0 = frame.to_xy(lat, lon)
    x1, y1 = frame.to_xy(lat + 1.0 / 111_000.0, lon)
    return math.degrees(math.atan2(x1 - x0, y1 - y0))


@pytest.mark.parametrize(
    "place, gamma_deg", [(APELSVOLL, 1.407), (WEST_NORWAY, -4.333), ((60.0, 9.0), 0.0)]
)
def test_the_convergence_is_the_angle_the_grid_turns_true_north_by(place, gamma_deg):
    frame = UtmFrame.around(*place)
    assert frame.epsg == 32632
    assert frame.convergence_deg(*place) == pytest.approx(gamma_deg, abs=0.001)
    assert frame.convergence_deg(*place) == pytest.approx(
        -grid_bearing_of_true_north(frame, *place), abs=1e-4
    )


@pytest.mark.parametrize("place", [APELSVOLL, WEST_NORWAY])
@pytest.mark.parametrize("true_deg", [0.0, 45.0, 90.0, 181.5, 270.0, 359.9])
def test_a_true_heading_goes_into_the_grid_and_back(place, true_deg):
    frame = UtmFrame.around(*place)
    theta = frame.theta_from_true(true_deg, *place)
    # The grid direction of the true heading, measured on the projection itself.
    expected = compass_to_theta(true_deg + grid_bearing_of_true_north(frame, *place))
    assert wrap_angle(theta - expected) == pytest.approx(0.0, abs=2e-6)
    assert frame.true_from_theta(theta, *place) == pytest.approx(true_deg % 360.0, abs=1e-6)


def test_true_east_at_apelsvoll_points_north_of_grid_east():
    frame = UtmFrame.around(*APELSVOLL)
    assert math.degrees(frame.theta_from_true(90.0, *APELSVOLL)) == pytest.approx(1.407, abs=1e-3)
    assert frame.true_from_theta(0.0, *APELSVOLL) == pytest.approx(91.407, abs=1e-3)


def test_true_north_at_4_degrees_east_points_east_of_grid_north():
    frame = UtmFrame.around(*WEST_NORWAY)
    assert math.degrees(frame.theta_from_true(0.0, *WEST_NORWAY)) == pytest.approx(
        90.0 - 4.333, abs=1e-3
    )
