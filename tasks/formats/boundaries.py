"""A field's outline from the polygons a file gives for it, with bounded work.

GEOS's repair (make_valid) and union cost grow with the number of places
where outlines cross, which a hostile file can make quadratic (10,000
overlapping squares: minutes and gigabytes). So the counts that drive that
cost are checked first, each with a limit and an early stop, and a repair
runs only on a polygon whose rings cross nowhere:

1. parts and corners are counted;
2. a polygon whose rings cross each other is refused: repairing a bow tie
   means guessing which lobe was meant;
3. pairs of polygons that touch or overlap are counted (an STRtree);
4. where the outlines of overlapping polygons cross, the crossings are
   counted (an STRtree of segments, queried a growing chunk at a time so a
   hostile chunk cannot fill memory);
5. only then are the polygons joined (shapely.union_all), with a warning
   saying how much overlapped, and the area is measured on the ellipsoid.
"""

from dataclasses import dataclass

import numpy as np
import shapely
from django.utils.formats import number_format
from django.utils.translation import gettext as _
from shapely import STRtree
from shapely.geometry import LinearRing, MultiPolygon, Polygon
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity, make_valid

from fleet.shapes import geodesic_area_m2

from .problems import FileProblem, whole
from .validate import Limits, RawField, RawPolygon, check_latlon


@dataclass
class Boundary:
    shape: Polygon | MultiPolygon
    warnings: list[str]
    area_m2: float
    overlap_m2: float = 0.0

    @property
    def holes(self) -> int:
        return sum(len(p.interiors) for p in getattr(self.shape, "geoms", [self.shape]))


def build_field(raw: RawField, limits: Limits) -> Boundary:
    """The field's polygon (lon, lat), repaired only when the repair is unambiguous."""
    if not raw.polygons:
        raise FileProblem(_("there is no polygon to use as a field boundary"), raw.where)
    if len(raw.polygons) > limits.max_parts:
        raise FileProblem(
            _("the field has %(count)s separate polygons; the most one field may have is %(limit)s")
            % {"count": whole(len(raw.polygons)), "limit": whole(limits.max_parts)},
            raw.where,
        )
    warnings = list(raw.warnings)
    parts, places = [], []
    for polygon in raw.polygons:
        made = _polygon(polygon, warnings, limits)
        pieces = list(getattr(made, "geoms", [made]))  # a repair can split a polygon
        parts += pieces
        places += [polygon.where] * len(pieces)
    shape, overlap_m2 = _joined(parts, places, raw.where, warnings, limits)
    return Boundary(_oriented(shape), warnings, geodesic_area_m2(shape), overlap_m2)


def _polygon(raw: RawPolygon, warnings: list[str], limits: Limits) -> Polygon | MultiPolygon:
    for ring in raw.rings:
        for lon, lat in ring:
            check_latlon(lat, lon, raw.where)
    outer = raw.rings[0] if raw.rings else []
    if len(set(outer)) < 3:
        raise FileProblem(_("a boundary needs at least three distinct corners"), raw.where)
    holes = [ring for ring in raw.rings[1:] if len(set(ring)) >= 3]
    if len(holes) < len(raw.rings) - 1:
        warnings.append(f"{raw.where}: " + _("a hole of fewer than three corners was left out"))
    polygon = Polygon(outer, holes)
    if polygon.is_valid:
        return polygon
    crossings = count_crossings(_rings(polygon), limits.max_crossings, raw.where)
    if not crossings:
        return _repair(polygon, raw.where, warnings)
    if crossings > limits.max_crossings or not _simple(outer):
        raise FileProblem(
            _(
                "the boundary is not a valid polygon (%(reason)s): its outline crosses itself, "
                "and guessing which part was meant would hide a drawing mistake"
            )
            % {"reason": explain_validity(polygon)},
            raw.where,
        )
    return _holes_cut_out(polygon, raw.where, warnings)


def _simple(ring: list[tuple[float, float]]) -> bool:
    return bool(LinearRing(ring).is_simple)


def _holes_cut_out(polygon: Polygon, where: str, warnings: list[str]) -> Polygon | MultiPolygon:
    """A hole that reaches over the field's edge (or over another hole) still means
    "not this": the field is its outside less every hole. Terminals write such
    holes for obstacles drawn roughly at the edge of a field."""
    if not all(_simple(list(ring.coords)) for ring in polygon.interiors):
        raise FileProblem(
            _("the boundary is not a valid polygon (%(reason)s): a hole's outline crosses itself")
            % {"reason": explain_validity(polygon)},
            where,
        )
    holes = shapely.union_all([Polygon(ring) for ring in polygon.interiors])
    cut = _only_polygons(Polygon(polygon.exterior).difference(holes), where)
    warnings.append(
        f"{where}: "
        + _(
            "a hole reaches over the field's edge or another hole (%(reason)s); "
            "the field is its outside less the holes"
        )
        % {"reason": explain_validity(polygon)}
    )
    return cut


def _repair(polygon: Polygon, where: str, warnings: list[str]) -> Polygon | MultiPolygon:
    """Repair only when the repaired area equals the drawn one.

    Rings that touch at a corner (a pinched field, a hole touching the edge)
    keep their area when split at the touch: unambiguous. A hole outside its
    field or two holes on top of each other do not, and are refused.
    """
    reason = explain_validity(polygon)
    drawn = _drawn_area(polygon)
    repaired = _only_polygons(make_valid(polygon), where)
    if abs(repaired.area - drawn) > 1e-6 * max(drawn, 1e-12):
        raise FileProblem(
            _("the boundary is not a valid polygon (%(reason)s)") % {"reason": reason}, where
        )
    warnings.append(f"{where}: " + _("the boundary was repaired (%(reason)s)") % {"reason": reason})
    return repaired


def _drawn_area(polygon: Polygon) -> float:
    """The area as drawn: rings' shoelace areas, holes subtracted (in degrees², for comparing)."""
    return abs(shapely.area(Polygon(polygon.exterior))) - sum(
        abs(shapely.area(Polygon(r))) for r in polygon.interiors
    )


def _joined(
    parts: list[Polygon], places: list[str], where: str, warnings: list[str], limits: Limits
) -> tuple[Polygon | MultiPolygon, float]:
    """The parts as one shape: their union where they touch or overlap, with the overlap."""
    if len(parts) == 1:
        return parts[0], 0.0
    # Pieces of one repaired polygon touch only at corners: that is a valid whole.
    pairs = [
        (a, b)
        for a, b in _touching_pairs(parts, where, limits.max_overlaps)
        if places[a] != places[b] or parts[a].intersection(parts[b]).area > 0
    ]
    if not pairs:
        return MultiPolygon(parts), 0.0
    involved = sorted({i for pair in pairs for i in pair})
    rings = [ring for i in involved for ring in _rings(parts[i])]
    crossings = count_crossings(rings, limits.max_crossings, where)
    if crossings > limits.max_crossings:
        raise FileProblem(
            _(
                "the outlines of the field's polygons cross each other at more than "
                "%(limit)s places; that is no drawing of a field"
            )
            % {"limit": whole(limits.max_crossings)},
            where,
        )
    union = _only_polygons(shapely.union_all(parts), where)
    overlap_m2 = max(0.0, sum(geodesic_area_m2(p) for p in parts) - geodesic_area_m2(union))
    warnings.append(_overlap_warning(places, pairs, overlap_m2))
    return union, overlap_m2


def _touching_pairs(parts: list[Polygon], where: str, limit: int) -> list[tuple[int, int]]:
    """Pairs of parts that touch or overlap, found with an index and counted with a limit."""
    tree = STRtree(parts)
    pairs: list[tuple[int, int]] = []
    for i, part in enumerate(parts):
        pairs += [(i, int(j)) for j in tree.query(part, predicate="intersects") if j > i]
        if len(pairs) > limit:
            raise FileProblem(
                _(
                    "more than %(limit)s pairs of the field's polygons overlap or touch; "
                    "a field is not drawn like that"
                )
                % {"limit": whole(limit)},
                where,
            )
    return pairs


def _overlap_warning(places: list[str], pairs: list[tuple[int, int]], overlap_m2: float) -> str:
    pair = _("%(one)s and %(other)s")
    shown = "; ".join(pair % {"one": places[a], "other": places[b]} for a, b in pairs[:3])
    if len(pairs) > 3:
        shown += " " + _("and %(count)s more pairs") % {"count": len(pairs) - 3}
    if overlap_m2 < 0.5:
        return _("%(pairs)s touch; the field is their union") % {"pairs": shown}
    hectares = number_format(round(overlap_m2 / 10_000, 2), 2, use_l10n=True)
    return _(
        "%(pairs)s overlap by %(area)s ha; the field is their union (the overlap counted once)"
    ) % {"pairs": shown, "area": hectares}


def count_crossings(rings: list[np.ndarray], limit: int, where: str = "") -> int:
    """Places where segments of the rings cross (not just touch), counted up to limit + 1.

    Candidates come from an STRtree of the segments' boxes, a chunk of
    segments at a time, the chunk small enough that one answer holds at most
    CHUNK_PAIRS pairs however the segments lie; neighbours in a ring always
    touch and are skipped; the rest are tested for crossing in one vectorised
    call. The boxes examined are capped too, so a tangle of long segments
    (every box over every other) is refused instead of tested pair by pair.
    """
    starts = np.concatenate([r[:-1] for r in rings if len(r) > 1])
    ends = np.concatenate([r[1:] for r in rings if len(r) > 1])
    ring_of = np.concatenate([np.full(len(r) - 1, k) for k, r in enumerate(rings) if len(r) > 1])
    lines = shapely.linestrings(np.stack([starts, ends], axis=1))
    tree = STRtree(lines)
    chunk = max(1, min(4096, CHUNK_PAIRS // len(lines)))
    found = examined = 0
    for start in range(0, len(lines), chunk):
        left, right = tree.query(lines[start : start + chunk])
        left = left + start
        keep = (left < right) & ~_neighbours(left, right, ring_of)
        examined += int(np.count_nonzero(keep))
        if examined > MAX_EXAMINED:
            raise FileProblem(
                _(
                    "the outline's lines lie over each other too often to be checked "
                    "(more than %(limit)s pairs); that is no drawing of a field"
                )
                % {"limit": whole(MAX_EXAMINED)},
                where,
            )
        found += int(np.count_nonzero(shapely.crosses(lines[left[keep]], lines[right[keep]])))
        if found > limit:
            break
    return found


# One answer of the segment index holds at most this many pairs (16 MB);
# and at most this many pairs of segments are tested for crossing in all.
CHUNK_PAIRS = 1_000_000
MAX_EXAMINED = 5_000_000


def _neighbours(left: np.ndarray, right: np.ndarray, ring_of: np.ndarray) -> np.ndarray:
    """Consecutive segments of one ring (and its last with its first) share a corner."""
    same_ring = ring_of[left] == ring_of[right]
    consecutive = right - left == 1
    first = np.searchsorted(ring_of, ring_of[left], side="left")
    last = np.searchsorted(ring_of, ring_of[left], side="right") - 1
    closing = (left == first) & (right == last)
    return same_ring & (consecutive | closing)


def _rings(polygon: Polygon) -> list[np.ndarray]:
    return [np.asarray(polygon.exterior.coords)] + [np.asarray(r.coords) for r in polygon.interiors]


def _only_polygons(geometry, where: str) -> Polygon | MultiPolygon:
    parts = [g for g in getattr(geometry, "geoms", [geometry]) if isinstance(g, Polygon)]
    parts += [
        p for g in getattr(geometry, "geoms", []) if isinstance(g, MultiPolygon) for p in g.geoms
    ]
    parts = [p for p in parts if not p.is_empty and p.area > 0]
    if not parts:
        raise FileProblem(_("the boundary encloses no area"), where)
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def _oriented(shape: Polygon | MultiPolygon) -> Polygon | MultiPolygon:
    # RFC 7946: outsides counter-clockwise, holes clockwise.
    if isinstance(shape, Polygon):
        return orient(shape, 1.0)
    return MultiPolygon([orient(p, 1.0) for p in shape.geoms])
