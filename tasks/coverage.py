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
"""

import heapq
import math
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
) -> CoveragePlan:
    """The route, its coverage and length for one field; ValueError if it cannot be planned.

    With `start_latlon` (the field's entry) the work begins at the swath end nearest to it.
    """
    _check_inputs(working_width_m, headland_m, min_turn_radius_m, followers)
    progress = on_progress or (lambda fraction: None)
    centre = boundary_lonlat.centroid
    utm = UtmFrame.around(centre.y, centre.x)
    field_xy = shapely.transform(boundary_lonlat, lambda c: _to_xy(utm, c))
    inner_xy = _inner(field_xy, headland_m)
    width = working_width_m * (followers + 1)
    if angle_deg is None:
        angle_deg = best_angle(inner_xy, field_xy, width, progress)
    progress(0.5)
    frame = _Frame(utm, (field_xy.centroid.x, field_xy.centroid.y), 90.0 - angle_deg)
    field_rot, inner_rot = frame.to_rotated(field_xy), frame.to_rotated(inner_xy)
    room = _room(field_rot, turn_depth_m(width, min_turn_radius_m))
    cells = _cells(_rows(inner_rot, room, width), field_rot, width / 2, min_turn_radius_m)
    progress(0.7)
    leader_offset = working_width_m / 2 if followers % 2 else 0.0
    route = _Router(field_rot, headland_m, min_turn_radius_m, leader_offset)
    path = route.drive(cells, frame.to_rotated_xy(start_latlon) if start_latlon else None)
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
    )
    progress(1.0)
    return plan


def _to_xy(utm: UtmFrame, lonlat: np.ndarray) -> np.ndarray:
    xs, ys = utm.many_to_xy(lonlat[:, 1], lonlat[:, 0])
    return np.column_stack([xs, ys])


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
) -> float:
    """The bearing that needs the fewest swath pieces (turns); ties go to the longest edge."""
    origin = (field_xy.centroid.x, field_xy.centroid.y)
    edge = _longest_edge_bearing(field_xy)
    best: tuple[float, float, float] | None = None
    for step, bearing in enumerate(range(0, 180)):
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


def _rows(inner_rot: BaseGeometry, room: BaseGeometry, width: float) -> list[list[_Swath]]:
    minx, miny, maxx, maxy = inner_rot.bounds
    rows = []
    for y in _offsets(miny, maxy, width):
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
        # Transits keep half the headland from the field's edge (and from holes).
        margin = min(headland_m / 2, 5.0)
        self.free = field_rot.buffer(-margin, join_style="mitre") if margin else field_rot
        self.free_check = self.free.buffer(0.01)
        shapely.prepare(self.free_check)

    def drive(self, cells: list[list[_Swath]], start: XY | None) -> list[XY]:
        path: list[XY] = []
        remaining = list(cells)
        while remaining:
            here = path[-1] if path else start
            cell, first, direction = self._nearest(remaining, here)
            remaining.remove(cell)
            order = cell if first == 0 else cell[::-1]
            swaths_path = self._cell_path(order, direction)
            if path:
                path += self._transit(path[-1], swaths_path[0])[1:-1]
            path += swaths_path
        return path

    def _nearest(self, cells: list[list[_Swath]], here: XY | None) -> tuple[list[_Swath], int, int]:
        options = [(c, first, d) for c in cells for first in (0, -1) for d in (1, -1)]
        if here is None:
            return options[0]
        return min(options, key=lambda o: math.dist(here, self._start(o[0][o[1]], o[2])))

    def _start(self, swath: _Swath, direction: int) -> XY:
        y = swath.y + direction * self.offset
        return (swath.x0, y) if direction > 0 else (swath.x1, y)

    def _cell_path(self, swaths: list[_Swath], direction: int) -> list[XY]:
        path: list[XY] = []
        for i, swath in enumerate(swaths):
            y = swath.y + direction * self.offset
            start, end = (swath.x0, swath.x1) if direction > 0 else (swath.x1, swath.x0)
            path += [(start, y), (end, y)]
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
