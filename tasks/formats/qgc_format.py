"""Mission Planner / QGroundControl missions: `QGC WPL 110` text and `.plan` JSON.

In a WPL file row 0 is the home position, not a place to drive to. Only
navigation commands with a position become waypoints; other commands are
skipped with a warning, except that DO_CHANGE_SPEED's speed is kept for the
waypoints after it, because that is what the autopilot would have done.
Altitude means nothing to a tractor and is ignored.
"""

import json

from .problems import FileProblem
from .text import decode
from .validate import RawRoute, Waypoint, parse_number

# MAV_CMD numbers: NAV_WAYPOINT, NAV_SPLINE_WAYPOINT are places to drive through.
NAVIGATION = {16: "NAV_WAYPOINT", 82: "NAV_SPLINE_WAYPOINT"}
DO_CHANGE_SPEED = 178
KNOWN_NAMES = {
    17: "NAV_LOITER_UNLIM",
    18: "NAV_LOITER_TURNS",
    19: "NAV_LOITER_TIME",
    20: "NAV_RETURN_TO_LAUNCH",
    21: "NAV_LAND",
    22: "NAV_TAKEOFF",
    177: "DO_JUMP",
    178: "DO_CHANGE_SPEED",
    183: "DO_SET_SERVO",
    206: "DO_SET_CAM_TRIGG_DIST",
}
# MAV_FRAME: global positions; local frames (1, 7, ...) are metres, not degrees.
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}


class _Mission:
    """Collects waypoints and warnings the same way for both file kinds."""

    def __init__(self) -> None:
        self.points: list[Waypoint] = []
        self.warnings: list[str] = []
        self.speed: float | None = None
        self.altitude_seen = False

    def add(self, command: int, frame: int, params: list, where: str) -> None:
        if command == DO_CHANGE_SPEED:
            self.speed = parse_number(params[1], "speed", where)
            self.warnings.append(
                f"{where}: DO_CHANGE_SPEED is not a waypoint; its {self.speed:g} m/s "
                "is used for the waypoints after it"
            )
        elif command in NAVIGATION:
            self._waypoint(frame, params, where)
        else:
            name = KNOWN_NAMES.get(command, f"command {command}")
            self.warnings.append(f"{where}: {name} is not a waypoint; skipped")

    def _waypoint(self, frame: int, params: list, where: str) -> None:
        if frame not in GLOBAL_FRAMES:
            raise FileProblem(f"frame {frame} is a local frame in metres, not lat/lon", where)
        lat = parse_number(params[4], "latitude", where)
        lon = parse_number(params[5], "longitude", where)
        if params[6] not in (None, "") and parse_number(params[6], "altitude", where) != 0:
            self.altitude_seen = True
        self.points.append(Waypoint(lat, lon, self.speed, where))

    def result(self) -> RawRoute:
        if self.altitude_seen:
            self.warnings.append("altitudes are ignored; a ground vehicle follows the ground")
        return RawRoute(self.points, self.warnings)


def read_wpl(data: bytes) -> RawRoute:
    lines = decode(data).splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL"):
        raise FileProblem("a waypoint file must start with 'QGC WPL 110'", "line 1")
    mission = _Mission()
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split("\t") if "\t" in line else line.split()
        where = f"line {number}"
        if len(cells) < 12:
            raise FileProblem(f"a waypoint line needs 12 columns; found {len(cells)}", where)
        if cells[0].strip() == "0":
            mission.warnings.append(
                f"{where}: the home position (row 0) is not a waypoint; skipped"
            )
            continue
        command = int(parse_number(cells[3], "command", where))
        frame = int(parse_number(cells[2], "frame", where))
        mission.add(command, frame, cells[4:11], where)
    return mission.result()


def read_plan(data: bytes) -> RawRoute:
    try:
        document = json.loads(data.decode("utf-8-sig"))
    except json.JSONDecodeError as problem:
        raise FileProblem(
            f"the .plan file is not valid JSON ({problem.msg})", f"line {problem.lineno}"
        ) from None
    items = (document.get("mission") or {}).get("items")
    if not isinstance(items, list):
        raise FileProblem("the .plan file has no mission items")
    mission = _Mission()
    for number, item in enumerate(items, start=1):
        _plan_item(mission, item, f"mission item {number}")
    return mission.result()


def _plan_item(mission: _Mission, item: object, where: str) -> None:
    if not isinstance(item, dict):
        raise FileProblem("a mission item must be a JSON object", where)
    if item.get("type") == "ComplexItem":
        # Surveys and corridor scans carry their generated waypoints inside.
        inner = (item.get("TransectStyleComplexItem") or {}).get("Items") or []
        kind = item.get("complexItemType", "complex item")
        mission.warnings.append(f"{where}: the {kind}'s {len(inner)} generated items are used")
        for number, sub in enumerate(inner, start=1):
            _plan_item(mission, sub, f"{where}, item {number}")
        return
    params = item.get("params")
    if not isinstance(params, list) or len(params) < 7:
        raise FileProblem("a mission item needs 7 params", where)
    mission.add(int(item.get("command", -1)), int(item.get("frame", 3)), params, where)
