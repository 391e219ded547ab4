"""WGS84 <-> UTM and heading conventions, tested both ways."""

import math

import pytest

from fleet.geo import UtmFrame, compass_to_theta, theta_to_compass, utm_epsg, utm_zone


def test_apelsvoll_is_in_zone_32_north():
    assert utm_zone(60.8707, 10.6108) == 32
    assert utm_epsg(60.8707, 10.6108) == 32632


def test_norways_exception_widens_zone_32():
    assert utm_zone(60.0, 5.5) == 32  # would be 31 by the 6-degree rule
    assert utm_zone(50.0, 5.5) == 31
    assert utm_zone(78.0, 15.0) == 33  # Svalbard


def test_a_round_trip_returns_the_same_point():
    frame = UtmFrame.around(60.8707, 10.6108)
    x, y = frame.to_xy(60.8707, 10.6108)
    assert 500_000 < x < 700_000 and 6_700_000 < y < 6_800_000
    lat, lon = frame.to_latlon(x + 100.0, y)
    x2, _ = frame.to_xy(lat, lon)
    assert x2 == pytest.approx(x + 100.0, abs=1e-6)


@pytest.mark.parametrize(
    "compass, theta", [(0, math.pi / 2), (90, 0.0), (180, -math.pi / 2), (270, math.pi)]
)
def test_compass_and_theta_convert_both_ways(compass, theta):
    assert compass_to_theta(compass) == pytest.approx(theta)
    assert theta_to_compass(theta) == pytest.approx(compass % 360)
