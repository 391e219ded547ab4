"""Coverage planning: a boustrophedon route that works a whole field.

The field is shrunk by the headland; the inner area is cut by parallel
swaths one working width apart (the formation's width when a leader has
followers), split into cells where a hole or a notch would make the next
swath unreachable by a headland turn, and the cells are joined by the
shortest way along the headland. Turns are drivable at the minimum turning
radius: a U (two quarter circles and a straight) when the swaths are at
least 2R apart, else a bulb (Ω) turn that first swings away.

All geometry is in the farm's UTM metres (agents.geo.UtmFrame), in a frame
turned so that the swaths run along x. `angle_deg` is the swaths' compass
bearing in [0, 180): 0 means north-south swaths, 90 east-west.

The work is bounded (Bounds): a field larger than the area cap, or that needs more
swaths than the swath cap, or that lies outside the farm's fence or far from its
yard, is refused before any swath is cut, with the limit named; a plan that runs
past its time limit stops at the next check.
"""

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from agents.geo import UtmFrame

XY = tuple[float, float]
# Below this length a swath piece is a corner scrap, not worth a turn.
MIN_SWATH_M = 1.0
FENCE_SHARE = 0.5  # at least half of a field must lie inside the farm's fence


class PlanRefused(ValueError):
    """A plan over a limit; `where` names the input at fault (the API answers 400)."""

    def __init__(self, message: str, where: str = "") -> None:
        super().__init__(message)
        self.where = where


@dataclass(frozen=True)
class Bounds:
    """What one plan may take on (settings.COVERAGE_*)."""

    max_area_ha: float = 1000.0
    max_swaths: int = 1000
    time_limit_s: float | None = None
    fence_lonlat: BaseGeometry | None = None  # the farm's fence
    yard_latlon: tuple[float, float] | None = None  # the farm's yard, for a farm without one
    max_distance_m: float = 20_000.0
    instead: str = ""  # what to do instead, said with a refusal for swaths or time


class _Budget:
    """The plan's time limit, checked between steps (a thread cannot be stopped from
    outside; Celery's own limit is the backstop on a worker)."""

    def __init__(self, limit_s: float | None, instead: str = "") -> None:
        self.limit_s = limit_s
        self.deadline = None if limit_s is None else time.monotonic() + limit_s
        self.instead = f"; {instead}" if instead else ""

    def check(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise PlanRefused(
                f"the plan went past its time limit of {self.limit_s:g} s{self.instead}"
            )


@dataclass
class CoveragePlan:
    points: list[tuple[float, float]]  # (lat, lon) in driving order
    coverage_pct: float  # of the field's inner area (inside the headland)
    length_m: float
    swath_count: int
    angle_deg: float  # compass bearing of the swaths
    swaths: list[tuple[tuple[float, float], tuple[float, float]]]  # (lat, lon) ends, as worked
    formation_width_m: float
    leader_offset_m: float  # the leader drives this far left of the formation's centre
    inner_area_ha: float
    warnings: list[str] = field(default_factory=list)
    # The rows as driven, (lat, lon) ends: the implement works on these legs, not in turns.
    working_legs: list[tuple[tuple[float, float], tuple[float, float]]] = field(
        default_factory=list
    )


@dataclass
class _Swath:
    y: float
    x0: float
    x1: float
    # How far along its line the swath and its turns may reach (see _room).
    reach0: float = -math.inf
    reach1: float = math.inf


@dataclass
class _Frame:
    """The field in metres, turned so that swaths run along +x."""

    utm: UtmFrame
    origin: XY
    phi_deg: float  # the swath direction, degrees counter-clockwise from UTM east

    def to_rotated(self, geometry: BaseGeometry) -> BaseGeometry:
        return affinity.rotate(geometry, -self.phi_deg, origin=self.origin)

    def to_rotated_xy(self, latlon: tuple[float, float]) -> XY:
        point = self.to_rotated(Point(self.utm.to_xy(*latlon)))
        return point.x, point.y

    def to_latlon(self, points: list[XY]) -> list[tuple[float, float]]:
        if not points:
            return []
        line = affinity.rotate(LineString(points + points[-1:]), self.phi_deg, origin=self.origin)
        xs, ys = zip(*list(line.coords)[:-1], strict=True)
        lats, lons = self.utm.many_to_latlon(list(xs), list(ys))
        return [(float(a), float(b)) for a, b in zip(lats, lons, strict=True)]


def plan_coverage(
    boundary_lonlat: Polygon | MultiPolygon,
    working_width_m: float,
    headland_m: float,
    min_turn_radius_m: float,
    angle_deg: float | None = None,
    followers: int = 0,
    on_progress: Callable[[float], None] | None = None,
    start_latlon: tuple[float, float] | None = None,
    bounds: Bounds | None = None,
) -> CoveragePlan:
    """The route, its coverage and length for one field; ValueError if it cannot be planned
    (PlanRefused, naming the limit, if it is over one of `bounds`).

    With `start_latlon` (the field's entry) the work begins at the swath end nearest to it.
    """
    _check_inputs(working_width_m, headland_m, min_turn_radius_m, followers)
    bounds = bounds or Bounds()
    budget = _Budget(bounds.time_limit_s, bounds.instead)
    progress = on_progress or (lambda fraction: None)
    utm, field_xy = _in_metres(boundary_lonlat)
    _check_place(utm, field_xy, bounds)
    inner_xy = _inner(field_xy, headland_m)
    width = working_width_m * (followers + 1)
    allowed = _check_swaths(
        inner_xy, (field_xy.centroid.x, field_xy.centroid.y), width, angle_deg, bounds
    )
    if angle_deg is None:
        angle_deg = best_angle(inner_xy, field_xy, width, progress, allowed, budget)
    progress(0.5)
    frame = _Frame(utm, (field_xy.centroid.x, field_xy.centroid.y), 90.0 - angle_deg)
    field_rot, inner_rot = frame.to_rotated(field_xy), frame.to_rotated(inner_xy)
    room = _room(field_rot, turn_depth_m(width, min_turn_radius_m))
    rows = _rows(inner_rot, room, width, budget)
    budget.check()
    cells = _cells(rows, field_rot, width / 2, min_turn_radius_m)
    progress(0.7)
    leader_offset = working_width_m / 2 if followers % 2 else 0.0
    route = _Router(field_rot, headland_m, min_turn_radius_m, leader_offset)
    path = route.drive(cells, frame.to_rotated_xy(start_latlon) if start_latlon else None, budget)
    progress(0.9)
    swaths = [s for cell in cells for s in cell]
    plan = CoveragePlan(
        points=frame.to_latlon(path),
        coverage_pct=_coverage_pct(swaths, inner_rot, width),
        length_m=LineString(path).length if len(path) > 1 else 0.0,
        swath_count=len(swaths),
        angle_deg=angle_deg % 180.0,
        swaths=[_ends(frame, s) for s in swaths],
        formation_width_m=width,
        leader_offset_m=leader_offset,
        inner_area_ha=inner_xy.area / 10_000.0,
        warnings=route.warnings + _turn_warnings(headland_m, width, min_turn_radius_m),
        working_legs=[(a, b) for a, b in (frame.to_latlon(list(leg)) for leg in route.rows)],
    )
    progress(1.0)
    return plan


def _to_xy(utm: UtmFrame, lonlat: np.ndarray) -> np.ndarray:
    xs, ys = utm.many_to_xy(lonlat[:, 1], lonlat[:, 0])
    return np.column_stack([xs, ys])


def _in_metres(boundary_lonlat: BaseGeometry) -> tuple[UtmFrame, BaseGeometry]:
    centre = boundary_lonlat.centroid
    utm = UtmFrame.around(centre.y, centre.x)
    return utm, shapely.transform(boundary_lonlat, lambda c: _to_xy(utm, c))


# --- bounds ---------------------------------------------------------------------


def check_bounds(
    boundary_lonlat: BaseGeometry,
    working_width_m: float,
    headland_m: float,
    angle_deg: float | None,
    followers: int,
    bounds: Bounds,
) -> None:
    """PlanRefused if the plan would be over one of `bounds`: the checks plan_coverage
    starts with, for a caller that wants the answer before it queues the plan."""
    _check_inputs(working_width_m, headland_m, 0.0, followers)
    utm, field_xy = _in_metres(boundary_lonlat)
    _check_place(utm, field_xy, bounds)
    inner_xy = _inner(field_xy, headland_m)
    centre = (field_xy.centroid.x, field_xy.centroid.y)
    _check_swaths(inner_xy, centre, working_width_m * (followers + 1), angle_deg, bounds)


def _check_place(utm: UtmFrame, field_xy: BaseGeometry, bounds: Bounds) -> None:
    area_ha = field_xy.area / 10_000.0
    if area_ha > bounds.max_area_ha:
        raise PlanRefused(
            f"the field is {area_ha:,.0f} ha; coverage is planned for fields of at most "
            f"{bounds.max_area_ha:,.0f} ha",
            "field",
        )
    if bounds.fence_lonlat is not None:
        fence_xy = shapely.transform(bounds.fence_lonlat, lambda c: _to_xy(utm, c))
        inside = field_xy.intersection(fence_xy).area / field_xy.area if field_xy.area else 0
        if inside < FENCE_SHARE:
            raise PlanRefused(
                f"{100 * (1 - inside):.0f} % of the field lies outside the farm's fence; "
                f"at least {100 * FENCE_SHARE:.0f} % must lie inside it",
                "field",
            )
    elif bounds.yard_latlon is not None:
        yard = Point(utm.to_xy(*bounds.yard_latlon))
        away_m = field_xy.distance(yard)
        if away_m > bounds.max_distance_m:
            raise PlanRefused(
                f"the field is {away_m / 1000:,.1f} km from the farm; coverage is planned "
                f"for fields within {bounds.max_distance_m / 1000:g} km of it",
                "field",
            )


def _swath_counts(inner_xy: BaseGeometry, origin: XY, width: float) -> np.ndarray:
    """How many swaths each whole-degree bearing 0..179 needs (cheap: from the convex
    hull's corners, whose extent across the swaths is the field's)."""
    corners = np.asarray(inner_xy.convex_hull.exterior.coords) - np.asarray(origin)
    phi = np.radians(90.0 - np.arange(180.0))[:, None]
    # The y of each corner once the field is turned by -phi (as _Frame.to_rotated does).
    across = -np.sin(phi) * corners[:, 0] + np.cos(phi) * corners[:, 1]
    height = across.max(axis=1) - across.min(axis=1)
    counts = np.ceil((height - width) / width - 1e-9) + 1
    return np.where(height <= width, 1, counts).astype(int)


def _check_swaths(
    inner_xy: BaseGeometry, origin: XY, width: float, angle_deg: float | None, bounds: Bounds
) -> np.ndarray:
    """The bearings whose swaths are within the cap; PlanRefused if none is (or the
    given angle is not)."""
    counts = _swath_counts(inner_xy, origin, width)
    if angle_deg is not None:
        phi = math.radians(90.0 - angle_deg)
        corners = np.asarray(inner_xy.convex_hull.exterior.coords) - np.asarray(origin)
        across = -math.sin(phi) * corners[:, 0] + math.cos(phi) * corners[:, 1]
        needed = len(_offsets(float(across.min()), float(across.max()), width))
    else:
        needed = int(counts.min())
    if needed > bounds.max_swaths:
        advice = f"; {bounds.instead}" if bounds.instead else ""
        raise PlanRefused(
            f"a {width:g} m working width needs {needed:,} swaths here; a plan may have at "
            f"most {bounds.max_swaths:,}{advice}",
            "working_width_m",
        )
    return counts <= bounds.max_swaths


def _check_inputs(width: float, headland: float, radius: float, followers: int) -> None:
    if not width > 0:
        raise ValueError("the working width must be more than 0 m")
    if headland < 0 or radius < 0:
        raise ValueError("the headland width and the turning radius cannot be negative")
    if followers < 0:
        raise ValueError("the number of followers cannot be negative")


def _inner(field_xy: BaseGeometry, headland_m: float) -> BaseGeometry:
    # Mitred joins keep the field's straight edges and corners as the farmer drew them.
    inner = field_xy.buffer(-headland_m, join_style="mitre") if headland_m else field_xy
    if inner.is_empty or inner.area < 1.0:
        raise ValueError(f"a {headland_m:g} m headland leaves nothing of the field to work")
    return inner


def _room(field_rot: BaseGeometry, depth_m: float) -> BaseGeometry:
    """Where swaths may reach: far enough from the edge for the turn after them."""
    room = field_rot.buffer(-depth_m, join_style="mitre") if depth_m else field_rot
    return room if not room.is_empty else field_rot


def _ends(frame: _Frame, s: _Swath) -> tuple[tuple[float, float], tuple[float, float]]:
    a, b = frame.to_latlon([(s.x0, s.y), (s.x1, s.y)])
    return a, b


# --- the swath angle ---------------------------------------------------------


def best_angle(
    inner_xy: BaseGeometry,
    field_xy: BaseGeometry,
    width: float,
    progress: Callable[[float], None] = lambda f: None,
    allowed: np.ndarray | None = None,
    budget: _Budget | None = None,
) -> float:
    """The bearing that needs the fewest swath pieces (turns); ties go to the longest edge.
    Only the `allowed` bearings are tried (those within the swath cap)."""
    origin = (field_xy.centroid.x, field_xy.centroid.y)
    edge = _longest_edge_bearing(field_xy)
    best: tuple[float, float, float] | None = None
    for step, bearing in enumerate(range(0, 180)):
        if allowed is not None and not allowed[bearing]:
            continue
        if budget is not None:
            budget.check()
        rotated = affinity.rotate(inner_xy, -(90.0 - bearing), origin=origin)
        turns = _piece_count(rotated, width)
        cost = (turns, _bearing_gap(bearing, edge), float(bearing))
        best = cost if best is None or cost < best else best
        if step % 20 == 0:
            progress(0.5 * step / 180)
    assert best is not None
    return best[2]


def _piece_count(rotated: BaseGeometry, width: float) -> int:
    minx, miny, maxx, maxy = rotated.bounds
    lines = shapely.linestrings(
        [[(minx - 1, y), (maxx + 1, y)] for y in _offsets(miny, maxy, width)]
    )
    pieces = shapely.intersection(lines, rotated)
    return int(shapely.get_num_geometries(pieces).sum())


def _longest_edge_bearing(field_xy: BaseGeometry) -> float:
    polygons = getattr(field_xy, "geoms", [field_xy])
    coords = max(polygons, key=lambda p: p.area).exterior.coords
    (ax, ay), (bx, by) = max(
        zip(coords, coords[1:], strict=False),
        key=lambda e: math.dist(e[0], e[1]),
    )
    return math.degrees(math.atan2(bx - ax, by - ay)) % 180.0


def _bearing_gap(a: float, b: float) -> float:
    gap = abs(a - b) % 180.0
    return min(gap, 180.0 - gap)


# --- swaths and cells ----------------------------------------------------------


def _offsets(miny: float, maxy: float, width: float) -> list[float]:
    """Swath centres from edge to edge, at most a width apart.

    The first and last strip touch the inner area's edges; the spacing is
    shrunk (overlap) rather than letting the last strip hang outside.
    """
    height = maxy - miny
    if height <= width:
        return [(miny + maxy) / 2]
    count = math.ceil((height - width) / width - 1e-9) + 1
    spacing = (height - width) / (count - 1)
    return [miny + width / 2 + k * spacing for k in range(count)]


def _rows(
    inner_rot: BaseGeometry, room: BaseGeometry, width: float, budget: _Budget
) -> list[list[_Swath]]:
    minx, miny, maxx, maxy = inner_rot.bounds
    rows = []
    for n, y in enumerate(_offsets(miny, maxy, width)):
        if n % 50 == 0:
            budget.check()
        swaths = _pieces(LineString([(minx - 1, y), (maxx + 1, y)]), inner_rot, y)
        strip = box(minx - 1, y - width / 2, maxx + 1, y + width / 2).intersection(inner_rot)
        swaths = [_stretched(s, swaths, strip, room) for s in swaths]
        rows.append(sorted((s for s in swaths if s.x1 - s.x0 >= MIN_SWATH_M), key=lambda s: s.x0))
    return rows


def _pieces(line: LineString, area: BaseGeometry, y: float) -> list[_Swath]:
    cut = line.intersection(area)
    parts = [g for g in getattr(cut, "geoms", [cut]) if isinstance(g, LineString) and g.length]
    return [_Swath(y, *sorted((g.coords[0][0], g.coords[-1][0]))) for g in parts]


def _stretched(swath: _Swath, row: list[_Swath], strip: BaseGeometry, room: BaseGeometry) -> _Swath:
    """The swath lengthened to work its whole strip where a slanted edge cuts it.

    The centre line meets a slanted edge before the boom's far corner does, so
    a swath cut at the centre line leaves a wedge unworked at each end. It is
    lengthened to the strip's extent, but never beyond `room` (the field less
    the depth of a turn), so the turn after it still stays in the field.
    """
    parts = [p for p in getattr(strip, "geoms", [strip]) if p.intersects(_line(swath))]
    allowed = [a for a in _pieces(_line(swath, 1e6), room, swath.y) if _overlaps(a, swath)]
    ax0 = min((a.x0 for a in allowed), default=swath.x0)
    ax1 = max((a.x1 for a in allowed), default=swath.x1)
    if len(parts) != 1 or sum(1 for s in row if parts[0].intersects(_line(s))) != 1:
        # A notch or hole inside the strip: keep the plain cut.
        return _Swath(swath.y, swath.x0, swath.x1, min(ax0, swath.x0), max(ax1, swath.x1))
    px0, _, px1, _ = parts[0].bounds
    x0, x1 = min(swath.x0, max(px0, ax0)), max(swath.x1, min(px1, ax1))
    return _Swath(swath.y, x0, x1, min(ax0, swath.x0), max(ax1, swath.x1))


def _line(swath: _Swath, reach: float = 0.0) -> LineString:
    return LineString([(swath.x0 - reach, swath.y), (swath.x1 + reach, swath.y)])


def _cells(
    rows: list[list[_Swath]], field_rot: BaseGeometry, max_trim_m: float, radius_m: float
) -> list[list[_Swath]]:
    """Boustrophedon cells: runs of swaths where each follows the one before it.

    A swath continues a cell only when it overlaps that cell's last swath and
    nothing else does, and when both turns between them (either may be driven)
    stay in the field; at a hole or a notch the cells split, so no turn
    crosses either.
    """
    reachable = field_rot.buffer(0.01)
    shapely.prepare(reachable)
    cells: list[list[_Swath]] = []
    open_cells: list[list[_Swath]] = []
    for row in rows:
        next_open = []
        for swath in row:
            cell = _continued(open_cells, row, swath, reachable, max_trim_m, radius_m)
            if cell is None:
                cell = [swath]
                cells.append(cell)
            else:
                cell.append(swath)
            next_open.append(cell)
        open_cells = next_open
    for cell in cells:
        _fit_turns(cell)
    return cells


def _fit_turns(cell: list[_Swath]) -> None:
    """Trim neighbouring swaths so the turn between them fits at both their rows.

    Two swaths meet at the farther of their ends before turning; on a slanted
    edge that point can lie beyond the other row's reach, and the turn would
    leave the field. Either end may be the turn, so both are fitted.
    """
    for a, b in zip(cell, cell[1:], strict=False):
        left, right = max(a.reach0, b.reach0), min(a.reach1, b.reach1)
        for s in (a, b):
            x0, x1 = max(s.x0, left), min(s.x1, right)
            if x1 - x0 >= MIN_SWATH_M:
                s.x0, s.x1 = x0, x1


def _overlaps(a: _Swath, b: _Swath) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1


def _continued(
    open_cells: list[list[_Swath]],
    row: list[_Swath],
    swath: _Swath,
    reachable: BaseGeometry,
    max_trim_m: float,
    radius_m: float,
) -> list[_Swath] | None:
    candidates = [c for c in open_cells if _overlaps(c[-1], swath)]
    if len(candidates) != 1:
        return None
    cell = candidates[0]
    if [s for s in row if _overlaps(cell[-1], s)] != [swath]:
        return None
    last = cell[-1]
    if _trim_for_turns(last, swath) > max_trim_m:
        return None  # cutting the swaths back that far would leave too much unworked
    fits = all(reachable.covers(_turn_between(last, swath, side, radius_m)) for side in (1, -1))
    return cell if fits else None


def _trim_for_turns(a: _Swath, b: _Swath) -> float:
    left, right = max(a.reach0, b.reach0), min(a.reach1, b.reach1)
    return max(0.0, left - a.x0, left - b.x0, a.x1 - right, b.x1 - right)


def _turn_between(a: _Swath, b: _Swath, side: int, radius_m: float) -> LineString:
    """The way from a's end to b's on one side (+1 the +x end), once fitted for turns."""
    if side > 0:
        limit = min(a.reach1, b.reach1)
        a_end, b_end = min(a.x1, limit), min(b.x1, limit)
        x = max(a_end, b_end)
    else:
        limit = max(a.reach0, b.reach0)
        a_end, b_end = max(a.x0, limit), max(b.x0, limit)
        x = min(a_end, b_end)
    turn = headland_turn((x, a.y), side, b.y - a.y, radius_m)
    return LineString([(a_end, a.y), *turn, (b_end, b.y)])


# --- driving: cells in order, turns, and transits along the headland ----------


class _Router:
    def __init__(
        self, field_rot: BaseGeometry, headland_m: float, radius_m: float, offset_m: float
    ) -> None:
        self.radius = radius_m
        self.offset = offset_m
        self.warnings: list[str] = []
        self.rows: list[tuple[XY, XY]] = []  # the swaths' legs as driven
        # Transits keep half the headland from the field's edge (and from holes).
        margin = min(headland_m / 2, 5.0)
        self.free = field_rot.buffer(-margin, join_style="mitre") if margin else field_rot
        self.free_check = self.free.buffer(0.01)
        shapely.prepare(self.free_check)

    def drive(self, cells: list[list[_Swath]], start: XY | None, budget: _Budget) -> list[XY]:
        """The cells one after the other, each time the one whose start is nearest."""
        path: list[XY] = []
        # Each cell can be entered at either end swath, driving either way: four options.
        options = [(n, first, d) for n in range(len(cells)) for first in (0, -1) for d in (1, -1)]
        starts = np.array([self._start(cells[n][first], d) for n, first, d in options])
        left = np.ones(len(options), dtype=bool)
        while left.any():
            budget.check()
            here = path[-1] if path else start
            n, first, direction = options[_nearest(starts, left, here)]
            left[4 * n : 4 * n + 4] = False
            order = cells[n] if first == 0 else cells[n][::-1]
            swaths_path = self._cell_path(order, direction)
            if path:
                path += self._transit(path[-1], swaths_path[0])[1:-1]
            path += swaths_path
        return path

    def _start(self, swath: _Swath, direction: int) -> XY:
        y = swath.y + direction * self.offset
        return (swath.x0, y) if direction > 0 else (swath.x1, y)

    def _cell_path(self, swaths: list[_Swath], direction: int) -> list[XY]:
        path: list[XY] = []
        for i, swath in enumerate(swaths):
            y = swath.y + direction * self.offset
            start, end = (swath.x0, swath.x1) if direction > 0 else (swath.x1, swath.x0)
            path += [(start, y), (end, y)]
            self.rows.append(((start, y), (end, y)))
            if i + 1 < len(swaths):
                following = swaths[i + 1]
                next_y = following.y - direction * self.offset
                turn_x = max(end, following.x1) if direction > 0 else min(end, following.x0)
                path += headland_turn((turn_x, y), direction, next_y - y, self.radius)
            direction = -direction
        return _without_repeats(path)

    def _transit(self, a: XY, b: XY) -> list[XY]:
        """The shortest way from a to b inside the field, around holes."""
        if self.free_check.covers(LineString([a, b])):
            return [a, b]
        found = _shortest_path(self.free, self.free_check, a, b)
        if found is None:
            self.warnings.append(
                "parts of the field are not joined inside it; the route crosses between them"
            )
            return [a, b]
        return found


def _nearest(starts: np.ndarray, left: np.ndarray, here: XY | None) -> int:
    """The option whose start is nearest `here` (the first of equals), among those left;
    in numpy, since a field of 1,000 one-swath cells has 4,000 options at every step."""
    if here is None:
        return int(np.flatnonzero(left)[0])
    distance = np.hypot(starts[:, 0] - here[0], starts[:, 1] - here[1])
    distance[~left] = np.inf
    nearest = distance.min()
    # The near-equals again with math.dist, so a tie goes as it always went.
    close = np.flatnonzero(distance <= nearest + 1e-9 * max(1.0, nearest))
    return int(min(close, key=lambda k: math.dist(here, starts[k])))


def headland_turn(at: XY, direction: int, dy: float, radius_m: float) -> list[XY]:
    """A drivable turn from heading `direction` (±x) at `at` to the swath dy away.

    Built in the turn's own frame (u forward, v towards the next swath) and
    mirrored into place; a mirrored drivable path is still drivable.
    """
    side = 1.0 if dy >= 0 else -1.0
    local = _turn_shape(abs(dy), radius_m)
    return _without_repeats([(at[0] + direction * u, at[1] + side * v) for u, v in local])


def _turn_shape(d: float, r: float) -> list[XY]:
    if r <= 0:
        return [(0.0, 0.0), (0.0, d)]  # a pivot turn on the spot
    if d >= 2 * r:
        # U turn: quarter circle, straight across, quarter circle.
        return _arc((0, r), r, -90, 0) + _arc((0, d - r), r, 0, 90)
    # Bulb (Ω) turn: swing away on one circle, round a second, back on a third.
    cx = math.sqrt(4 * r * r - (r + d / 2) ** 2)
    phi = math.degrees(math.atan2(d / 2 + r, cx))
    return (
        _arc((0, -r), r, 90, phi)
        + _arc((cx, d / 2), r, phi - 180, 180 - phi)
        + _arc((0, d + r), r, -phi, -90)
    )


def turn_depth_m(d: float, r: float) -> float:
    """How far a turn reaches beyond the swath ends it joins."""
    if r <= 0:
        return 0.0
    if d >= 2 * r:
        return r
    return math.sqrt(4 * r * r - (r + d / 2) ** 2) + r


def _arc(centre: XY, r: float, start_deg: float, end_deg: float) -> list[XY]:
    sweep = end_deg - start_deg
    step = min(10.0, math.degrees(1.0 / r))  # about a metre between points
    count = max(2, math.ceil(abs(sweep) / step) + 1)
    return [
        (
            centre[0] + r * math.cos(math.radians(start_deg + sweep * k / (count - 1))),
            centre[1] + r * math.sin(math.radians(start_deg + sweep * k / (count - 1))),
        )
        for k in range(count)
    ]


def _without_repeats(path: list[XY]) -> list[XY]:
    kept: list[XY] = []
    for p in path:
        if not kept or math.dist(kept[-1], p) > 1e-6:
            kept.append(p)
    return kept


def _turn_warnings(headland_m: float, width: float, radius: float) -> list[str]:
    depth = turn_depth_m(width, radius)
    if depth > headland_m + 1e-6:
        return [
            f"the turns reach {depth:.1f} m beyond the swaths but the headland is only "
            f"{headland_m:g} m wide; turns may leave the field"
        ]
    return []


# --- shortest path inside a polygon (visibility graph) -----------------------


def _shortest_path(free: BaseGeometry, check: BaseGeometry, a: XY, b: XY) -> list[XY] | None:
    corners = _corners(free.simplify(0.2))
    nodes = [a, b] + corners
    n = len(nodes)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    lines = shapely.linestrings([[nodes[i], nodes[j]] for i, j in pairs])
    visible = shapely.covers(check, lines)
    graph: dict[int, list[tuple[int, float]]] = {i: [] for i in range(n)}
    for (i, j), ok in zip(pairs, visible, strict=True):
        if ok:
            cost = math.dist(nodes[i], nodes[j])
            graph[i].append((j, cost))
            graph[j].append((i, cost))
    return _dijkstra(graph, nodes, 0, 1)


def _corners(geometry: BaseGeometry) -> list[XY]:
    corners: list[XY] = []
    for polygon in getattr(geometry, "geoms", [geometry]):
        if not isinstance(polygon, Polygon):
            continue
        for ring in [polygon.exterior, *polygon.interiors]:
            corners += [(x, y) for x, y in list(ring.coords)[:-1]]
    return corners


def _dijkstra(
    graph: dict[int, list[tuple[int, float]]], nodes: list[XY], start: int, goal: int
) -> list[XY] | None:
    best = {start: 0.0}
    before: dict[int, int] = {}
    queue = [(0.0, start)]
    while queue:
        cost, node = heapq.heappop(queue)
        if node == goal:
            path = [goal]
            while path[-1] != start:
                path.append(before[path[-1]])
            return [nodes[i] for i in reversed(path)]
        if cost > best.get(node, math.inf):
            continue
        for other, step in graph[node]:
            if cost + step < best.get(other, math.inf):
                best[other] = cost + step
                before[other] = node
                heapq.heappush(queue, (cost + step, other))
    return None


# --- coverage -----------------------------------------------------------------


def _coverage_pct(swaths: list[_Swath], inner_rot: BaseGeometry, width: float) -> float:
    if not swaths or inner_rot.area <= 0:
        return 0.0
    strips = unary_union([box(s.x0, s.y - width / 2, s.x1, s.y + width / 2) for s in swaths])
    return 100.0 * strips.intersection(inner_rot).area / inner_rot.area


__all__ = ["CoveragePlan", "best_angle", "headland_turn", "plan_coverage"]
