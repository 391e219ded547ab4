"""Mission Planner / QGroundControl missions: `QGC WPL 110` text and `.plan` JSON.

The autopilots' own conventions are kept, because they are what the
vehicle would have done with the file:
- row 0 of a WPL file (and `plannedHomePosition` of a .plan) is the home
  position, not a place to drive to;
- a navigation command at latitude 0, longitude 0 means "where the vehicle
  is now" (ArduPilot), not a point in the Gulf of Guinea: skipped;
- DO_CHANGE_SPEED's ground speed applies to the waypoints after it
  (-1: no change, -2 or 0: back to the vehicle's default);
- a survey's or corridor scan's generated transects are waypoints;
  a structure scan circles a building at heights and is refused.
Other commands are skipped with a warning naming their line; altitude
means nothing to a tractor and is ignored. .plan version 1 (QGroundControl
before 3.2) kept positions in "coordinate" and params in "param1".."param4".
"""

from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop

from .geojson_format import load_json
from .problems import FileProblem, place
from .text import decode
from .validate import RawRoute, RouteFile, Upload, Waypoint, parse_number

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
    31: "NAV_LOITER_TO_ALT",
    93: "NAV_DELAY",
    112: "CONDITION_DELAY",
    113: "CONDITION_CHANGE_ALT",
    114: "CONDITION_DISTANCE",
    115: "CONDITION_YAW",
    177: "DO_JUMP",
    178: "DO_CHANGE_SPEED",
    183: "DO_SET_SERVO",
    189: "DO_LAND_START",
    203: "DO_DIGICAM_CONTROL",
    205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST",
    211: "DO_GRIPPER",
    530: "SET_CAMERA_MODE",
    2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE",
}
# MAV_FRAME: global positions; local frames (1, 7, ...) are metres, not degrees.
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
# SPEED_TYPE in DO_CHANGE_SPEED's param 1: climb and descent speeds are not ground speeds.
VERTICAL_SPEEDS = {2, 3}
TRANSECTS = {"survey", "CorridorScan", "corridorscan"}


class _Mission:
    """Collects waypoints and warnings the same way for both file kinds."""

    def __init__(self) -> None:
        self.points: list[Waypoint] = []
        self.warnings: list[str] = []
        self.speed: float | None = None
        self.altitude_seen = False

    def add(self, command: int, frame: int, params: list, where: str) -> None:
        if command == DO_CHANGE_SPEED:
            self._change_speed(params, where)
        elif command in NAVIGATION:
            self._waypoint(frame, params, where)
        else:
            name = KNOWN_NAMES.get(command) or _("command %(number)s") % {"number": command}
            skipped = _("%(command)s is not a waypoint; skipped") % {"command": name}
            self.warnings.append(f"{where}: {skipped}")

    def _change_speed(self, params: list, where: str) -> None:
        kind = _number_or(params[0], 1.0, gettext_noop("speed type"), where)
        speed = _number_or(params[1], -1.0, gettext_noop("speed"), where)
        if kind in VERTICAL_SPEEDS:
            ignored = _("DO_CHANGE_SPEED sets a climb or descent speed; ignored")
            self.warnings.append(f"{where}: {ignored}")
            return
        if speed == -1:
            return  # "no change"
        if speed <= 0:
            self.speed = None
            back = _("DO_CHANGE_SPEED returns to the vehicle's own speed")
            self.warnings.append(f"{where}: {back}")
            return
        self.speed = speed
        used = _(
            "DO_CHANGE_SPEED is not a waypoint; its %(speed)s m/s "
            "is used for the waypoints after it"
        ) % {"speed": f"{speed:g}"}
        self.warnings.append(f"{where}: {used}")

    def _waypoint(self, frame: int, params: list, where: str) -> None:
        if frame not in GLOBAL_FRAMES:
            raise FileProblem(
                _("frame %(frame)s is a local frame in metres, not lat/lon") % {"frame": frame},
                where,
            )
        lat = parse_number(params[4], gettext_noop("latitude"), where)
        lon = parse_number(params[5], gettext_noop("longitude"), where)
        if lat == 0 and lon == 0:
            skipped = _(
                "a waypoint at 0, 0 means the vehicle's current position (ArduPilot); skipped"
            )
            self.warnings.append(f"{where}: {skipped}")
            return
        if (
            params[6] not in (None, "")
            and parse_number(params[6], gettext_noop("altitude"), where) != 0
        ):
            self.altitude_seen = True
        self.points.append(Waypoint(lat, lon, self.speed, where))

    def result(self) -> RouteFile:
        if self.altitude_seen:
            self.warnings.append(_("altitudes are ignored; a ground vehicle follows the ground"))
        return RouteFile([RawRoute(self.points, self.warnings)])


def _number_or(value: object, default: float, what: str, where: str) -> float:
    return default if value in (None, "") else parse_number(value, what, where)


def _integer(value: object, what: str, where: str) -> int:
    number = parse_number(value, what, where)
    if number != int(number):
        raise FileProblem(
            _("%(what)s %(found)s is not a whole number")
            % {"what": _(what), "found": f"{number:g}"},
            where,
        )
    return int(number)


def read_wpl(upload: Upload) -> RouteFile:
    lines = decode(upload.data).splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL"):
        raise FileProblem(
            _("a waypoint file must start with 'QGC WPL 110'"), place(_("line %(number)s"), 1)
        )
    mission = _Mission()
    line_at = _("line %(number)s")
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split("\t") if "\t" in line else line.split()
        where = place(line_at, number)
        if len(cells) < 12:
            raise FileProblem(
                _("a waypoint line needs 12 columns; found %(count)s") % {"count": len(cells)},
                where,
            )
        if cells[0].strip() == "0":
            home = _("the home position (row 0) is not a waypoint; skipped")
            mission.warnings.append(f"{where}: {home}")
            continue
        command = _integer(cells[3], gettext_noop("command"), where)
        frame = _integer(cells[2], gettext_noop("frame"), where)
        mission.add(command, frame, cells[4:11], where)
    return mission.result()


def read_plan(upload: Upload) -> RouteFile:
    document = load_json(upload.data)
    if not isinstance(document, dict):
        raise FileProblem(_("the .plan file must hold one object"))
    mission_part = document.get("mission")
    items = mission_part.get("items") if isinstance(mission_part, dict) else None
    if not isinstance(items, list):
        raise FileProblem(_("the .plan file has no mission items"))
    mission = _Mission()
    item_at = _("mission item %(number)s")
    for number, item in enumerate(items, start=1):
        _plan_item(mission, item, place(item_at, number), nested=False)
    return mission.result()


def _plan_item(mission: _Mission, item: object, where: str, nested: bool) -> None:
    if not isinstance(item, dict):
        raise FileProblem(_("a mission item must be a JSON object"), where)
    if item.get("type") == "ComplexItem":
        if nested:
            raise FileProblem(_("a complex item inside a complex item is not a mission"), where)
        _complex_item(mission, item, where)
        return
    command = _integer(item.get("command", -1), gettext_noop("command"), where)
    frame = _integer(item.get("frame", 3), gettext_noop("frame"), where)
    mission.add(command, frame, _params(item, where), where)


def _params(item: dict, where: str) -> list:
    """The seven MAVLink params: version 2's "params", or version 1's param1..4 + coordinate."""
    params = item.get("params")
    if isinstance(params, list):
        if len(params) < 7:
            raise FileProblem(_("a mission item needs 7 params"), where)
        return params
    coordinate = item.get("coordinate")
    if isinstance(coordinate, list) and len(coordinate) >= 2:
        altitude = coordinate[2] if len(coordinate) > 2 else None
        head = [item.get(f"param{i}") for i in range(1, 5)]
        return head + [coordinate[0], coordinate[1], altitude]
    raise FileProblem(
        _("a mission item needs 'params' (version 2) or 'coordinate' (version 1)"), where
    )


def _complex_item(mission: _Mission, item: dict, where: str) -> None:
    kind = str(item.get("complexItemType", "complex item"))
    if kind.lower() == "structurescan":
        raise FileProblem(
            _(
                "a structure scan flies circles around a building at several heights; "
                "a ground vehicle cannot drive it (make the mission of waypoints or a survey)"
            ),
            where,
        )
    if kind not in TRANSECTS:
        raise FileProblem(
            _("a %(kind)s item cannot be driven; only waypoints and surveys") % {"kind": kind},
            where,
        )
    # QGroundControl stores the transects it generated, as mission items, with the survey.
    inner = (item.get("TransectStyleComplexItem") or {}).get("Items")
    if not isinstance(inner, list) or not inner:
        raise FileProblem(
            _(
                "the %(kind)s holds no generated transects (open and save the plan again in "
                "QGroundControl 3.5 or later)"
            )
            % {"kind": kind},
            where,
        )
    driven = _(
        "the %(kind)s's transects (%(count)s generated mission items) are driven as waypoints"
    ) % {"kind": kind, "count": len(inner)}
    mission.warnings.append(f"{where}: {driven}")
    item_at = _("item %(number)s")
    for number, sub in enumerate(inner, start=1):
        _plan_item(mission, sub, f"{where}, {place(item_at, number)}", nested=True)
