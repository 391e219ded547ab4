"""The demo farm from the paper (NIBIO Apelsvoll), shared by the server's seed_demo
and the simulated fleet, so the simulated vehicles drive where the map draws fields.

Geometry is given in metres east/north of the farm yard and turned into WGS84
with the farm's UTM frame.
"""

from dataclasses import dataclass

from agents.geo import UtmFrame

YARD_LAT, YARD_LON = 60.8707, 10.6108
FRAME = UtmFrame.around(YARD_LAT, YARD_LON)
YARD_X, YARD_Y = FRAME.to_xy(YARD_LAT, YARD_LON)


def latlon(east_m: float, north_m: float) -> tuple[float, float]:
    """A point given in metres from the yard, as (lat, lon)."""
    return FRAME.to_latlon(YARD_X + east_m, YARD_Y + north_m)


@dataclass(frozen=True)
class DemoField:
    name: str
    corners_m: tuple[tuple[float, float], ...]  # (east, north) from the yard, counter-clockwise
    entry_m: tuple[float, float]
    exit_m: tuple[float, float]
    headland_m: float = 12.0

    def ring_latlon(self) -> list[tuple[float, float]]:
        return [latlon(e, n) for e, n in self.corners_m]


FIELDS = (
    DemoField(
        "Storåker",
        ((40, -60), (260, -60), (260, 100), (40, 100)),
        entry_m=(40, 20),
        exit_m=(40, -40),
    ),
    DemoField(
        "Bekkeåker",
        ((40, -280), (220, -280), (220, -120), (40, -120)),
        entry_m=(40, -200),
        exit_m=(40, -140),
    ),
)
FENCE_M = ((-80, -330), (320, -330), (320, 160), (-80, 160))
CHARGING_STATION_M = (10.0, 0.0)
PARKING_M = (10.0, 25.0)

# name: (kind for the agents, kind for the server, start (east, north), heading deg)
VEHICLES = {
    "Arvaker": ("tractor", "manned_tractor", (20.0, 40.0), 90.0),
    "Alsvinn": ("robot", "robot_tractor", (20.0, 15.0), 90.0),
    "ACS": ("charger", "charging_station", CHARGING_STATION_M, 0.0),
}
ROBOT_MAX_SPEED_MPS = 2.5
