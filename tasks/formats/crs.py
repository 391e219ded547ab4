"""GeoJSON's 2008 "crs" member: coordinates in a map grid, turned into WGS84 with pyproj.

GDAL and QGIS write it for layers in UTM or a national grid. Some tools
write a projected crs over coordinates that are plainly degrees, so the
member is not trusted blindly: the coordinates must fit the grid's area of
use, or the file is refused naming the grid.
"""

import numpy as np
from django.utils.translation import gettext as _
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError

from .problems import FileProblem
from .validate import RawPolygon, Waypoint

# How far past its area of use a grid's coordinates may go (a field just over
# the edge of a UTM zone, drawn in that zone's grid, is still right).
MARGIN_M = 50_000.0


class Grid:
    """WGS84 (nothing to do), or a named grid whose coordinates are converted."""

    def __init__(self, crs: CRS | None = None) -> None:
        self.crs = crs
        self._to_wgs84 = Transformer.from_crs(crs, 4326, always_xy=True) if crs else None

    def label(self) -> str:
        if self.crs is None:
            return "WGS84"
        code = self.crs.to_epsg()
        return f"{self.crs.name} (EPSG:{code})" if code else self.crs.name

    def warnings(self) -> list[str]:
        if self.crs is None:
            return []
        return [_("coordinates converted to WGS84 from %(grid)s") % {"grid": self.label()}]

    def convert_points(self, points: list[Waypoint]) -> None:
        if self._to_wgs84 is None or not points:
            return
        xs = np.array([p.lon for p in points])
        ys = np.array([p.lat for p in points])
        lons, lats = self._convert(xs, ys, points[0].where)
        for point, lon, lat in zip(points, lons, lats, strict=True):
            point.lon, point.lat = float(lon), float(lat)

    def convert_rings(self, polygons: list[RawPolygon]) -> None:
        if self._to_wgs84 is None:
            return
        for polygon in polygons:
            rings = []
            for ring in polygon.rings:
                if not ring:
                    rings.append(ring)
                    continue
                xs, ys = np.array(ring, dtype=float).T[:2]
                lons, lats = self._convert(xs, ys, polygon.where)
                rings.append(list(zip(map(float, lons), map(float, lats), strict=True)))
            polygon.rings = rings

    def _convert(self, xs: np.ndarray, ys: np.ndarray, where: str):
        assert self._to_wgs84 is not None
        self._check_fit(xs, ys, where)
        lons, lats = self._to_wgs84.transform(xs, ys)
        return np.asarray(lons), np.asarray(lats)

    def _check_fit(self, xs: np.ndarray, ys: np.ndarray, where: str) -> None:
        assert self.crs is not None
        if self.crs.is_geographic:
            return  # degrees on another datum; the range checks follow
        # A field within 180 m of a grid's origin in both axes is no field: those
        # are degrees under a wrong crs member.
        degrees = bool(abs(xs).max() <= 180 and abs(ys).max() <= 90)
        if not degrees and _fits(_grid_bounds(self.crs), xs, ys):
            return
        seen = f"x {xs.min():g}..{xs.max():g}, y {ys.min():g}..{ys.max():g}"
        hint = (
            _(
                "they look like degrees, so the file's crs member is wrong: "
                "save the file again as WGS84 or remove its crs member"
            )
            if degrees
            else _("save the file again as WGS84 (EPSG:4326)")
        )
        raise FileProblem(
            _(
                "the file says its coordinates are in %(grid)s, but they do not fit that "
                "grid (%(seen)s); %(hint)s"
            )
            % {"grid": self.label(), "seen": seen, "hint": hint},
            where,
        )


def _fits(bounds, xs: np.ndarray, ys: np.ndarray) -> bool:
    if bounds is None:
        return True
    west, south, east, north = bounds
    return bool(
        xs.min() >= west - MARGIN_M
        and xs.max() <= east + MARGIN_M
        and ys.min() >= south - MARGIN_M
        and ys.max() <= north + MARGIN_M
    )


def grid_of(document: dict) -> Grid:
    """The grid a GeoJSON document's crs member names (WGS84 when it names none)."""
    member = document.get("crs")
    if not member:
        return Grid()
    name = _crs_name(member)
    try:
        crs = CRS.from_user_input(name)
    except (CRSError, TypeError, ValueError):
        raise FileProblem(
            _("the file's crs member names %(name)s, a grid pyproj does not know")
            % {"name": repr(name)}
        ) from None
    if crs.is_geographic and _is_wgs84_like(crs):
        return Grid()  # degrees already (CRS84, EPSG:4326, ETRS89 to within a metre)
    return Grid(crs)


def _crs_name(member: object) -> str:
    # {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}} (GDAL, QGIS)
    # {"type": "EPSG", "properties": {"code": 32632}} (older GeoJSON drafts)
    properties = member.get("properties") if isinstance(member, dict) else None
    if not isinstance(properties, dict):
        raise FileProblem(_("the file's crs member has no properties naming a grid"))
    if properties.get("name"):
        return str(properties["name"])
    if properties.get("code"):
        return f"EPSG:{properties['code']}"
    raise FileProblem(_("the file's crs member names no grid (only 'name' or 'code' are read)"))


def _is_wgs84_like(crs: CRS) -> bool:
    datum = (crs.datum.name if crs.datum else "").lower()
    return any(word in datum for word in ("1984", "wgs", "etrs", "european terrestrial"))


def _grid_bounds(crs: CRS | None) -> tuple[float, float, float, float] | None:
    """The grid's area of use in its own units (for UTM: metres), or None when unknown."""
    if crs is None or crs.area_of_use is None:
        return None
    area = crs.area_of_use
    to_grid = Transformer.from_crs(4326, crs, always_xy=True)
    try:
        return to_grid.transform_bounds(area.west, area.south, area.east, area.north)
    except Exception:  # pyproj raises ProjError subclasses for grids it cannot bound
        return None
