"""Geo helpers for the server: the same code the vehicles run (agents.geo)."""

from agents.geo import (  # noqa: F401
    UtmFrame,
    compass_to_theta,
    distance_m,
    theta_to_compass,
    utm_epsg,
    utm_zone,
    wrap_angle,
)
