"""The worked area of one field on one day, as a raster of pass counts.

The field is cut into square cells (a fraction of the narrowest implement's width)
in its UTM frame. A working segment (from one sample to the next) stamps the cells
whose centres lie inside its swath rectangle, so one sample costs O(width x step)
whatever the day has been, and the covered and covered-twice areas are running sums.

A vehicle's consecutive segments overlap at their joints (and curve through each
other's corners): a cell is counted once per pass. Each cell keeps the pass that last
stamped it and how far along that pass it was; the same pass within a swath's length
of that point is the same stamp, not a second pass.
"""

import math
import zlib
from dataclasses import dataclass

import numpy as np
from shapely import contains_xy
from shapely.geometry.base import BaseGeometry

CELLS_PER_WIDTH = 5.0  # cells across the narrowest swath: area within a fraction of a cell
MAX_CELLS = 6_000_000  # a 1000 ha field at 13 bytes a cell stays under 80 MB
SATURATED = 255


@dataclass
class Stamp:
    """What one segment did: areas in m²."""

    new_m2: float = 0.0  # cells no pass had covered before
    again_m2: float = 0.0  # cells covered before (by any pass): overlap
    twice_m2: float = 0.0  # cells that became covered exactly twice

    @property
    def worked_m2(self) -> float:
        return self.new_m2 + self.again_m2


class Raster:
    def __init__(self, field_xy: BaseGeometry, cell_m: float) -> None:
        minx, miny, maxx, maxy = field_xy.bounds
        cells = (maxx - minx) * (maxy - miny) / (cell_m * cell_m)
        if cells > MAX_CELLS:
            cell_m = math.sqrt((maxx - minx) * (maxy - miny) / MAX_CELLS)
        self.cell_m = cell_m
        self.x0, self.y0 = minx, miny
        self.nx = max(1, math.ceil((maxx - minx) / cell_m))
        self.ny = max(1, math.ceil((maxy - miny) / cell_m))
        xs = self.x0 + (np.arange(self.nx) + 0.5) * cell_m
        ys = self.y0 + (np.arange(self.ny) + 0.5) * cell_m
        grid_x, grid_y = np.meshgrid(xs, ys)
        self.inside = contains_xy(field_xy, grid_x, grid_y)
        self.count = np.zeros((self.ny, self.nx), dtype=np.uint8)
        # Pass ids to 32 bits: two passes alike there must also meet within a swath's
        # length of each other's point to be taken for one (tasks.work.tracker's ids).
        self.last_pass = np.zeros((self.ny, self.nx), dtype=np.uint32)
        self.last_s = np.zeros((self.ny, self.nx), dtype=np.float32)
        self.covered_m2 = 0.0
        self.twice_m2 = 0.0

    @property
    def cell_m2(self) -> float:
        return self.cell_m * self.cell_m

    def stamp(
        self,
        a: tuple[float, float],
        b: tuple[float, float],
        width_m: float,
        pass_id: int,
        s_m: float,
        joint: bool = False,
    ) -> Stamp:
        """Stamp the swath from a to b (its centre line, metres), `s_m` along pass
        `pass_id` at a. Returns the areas it worked.

        `joint`: the pass came into a along another segment. Where the path bends the
        two flat-ended rectangles leave a wedge open on the outside of the bend (with
        GNSS noise, at every sample), so the segment is stamped with a round start
        there: the union is the swath of the whole path, as a sprayer's would be."""
        ax, ay = a
        dx, dy = b[0] - ax, b[1] - ay
        length = math.hypot(dx, dy)
        half = width_m / 2
        if length < 1e-6:
            return Stamp()
        ux, uy = dx / length, dy / length
        # The rectangle's bounding box, in cells.
        xs = (ax, b[0])
        ys = (ay, b[1])
        reach_x, reach_y = (half, half) if joint else (abs(uy) * half, abs(ux) * half)
        i0 = max(0, int((min(xs) - reach_x - self.x0) / self.cell_m))
        i1 = min(self.nx, int((max(xs) + reach_x - self.x0) / self.cell_m) + 1)
        j0 = max(0, int((min(ys) - reach_y - self.y0) / self.cell_m))
        j1 = min(self.ny, int((max(ys) + reach_y - self.y0) / self.cell_m) + 1)
        if i0 >= i1 or j0 >= j1:
            return Stamp()
        cx = self.x0 + (np.arange(i0, i1) + 0.5) * self.cell_m - ax
        cy = self.y0 + (np.arange(j0, j1) + 0.5) * self.cell_m - ay
        along = cx[None, :] * ux + cy[:, None] * uy
        across = cy[:, None] * ux - cx[None, :] * uy
        hit = (along >= 0) & (along < length) & (np.abs(across) <= half)
        if joint:
            hit |= (along < 0) & (along * along + across * across <= half * half)
        window = (slice(j0, j1), slice(i0, i1))
        hit &= self.inside[window]
        if not hit.any():
            return Stamp()
        s_here = (s_m + along).astype(np.float32)
        pass_id = pass_id % 2**32
        passes, last_s, count = self.last_pass[window], self.last_s[window], self.count[window]
        # The same pass, come back within a swath's length: the joint of two segments.
        same = (passes == pass_id) & (np.abs(s_here - last_s) <= max(width_m, 2 * self.cell_m))
        fresh = hit & ~same
        before = count[fresh]
        new = int(np.count_nonzero(before == 0))
        again = int(before.size - new)
        twice = int(np.count_nonzero(before == 1))
        count[fresh] = np.minimum(before.astype(np.int16) + 1, SATURATED).astype(np.uint8)
        passes[hit] = pass_id
        last_s[hit] = s_here[hit]
        area = self.cell_m2
        self.covered_m2 += new * area
        self.twice_m2 += twice * area
        return Stamp(new * area, again * area, twice * area)

    def field_m2(self) -> float:
        return float(np.count_nonzero(self.inside)) * self.cell_m2

    # --- stored as one compressed blob -------------------------------------------

    def dumps(self) -> bytes:
        head = np.array(
            [self.x0, self.y0, self.cell_m, self.covered_m2, self.twice_m2, self.ny, self.nx]
        )
        parts = [head, self.inside, self.count, self.last_pass, self.last_s]
        return zlib.compress(b"".join(part.tobytes() for part in parts), 1)

    @classmethod
    def loads(cls, blob: bytes) -> "Raster":
        data = zlib.decompress(blob)
        head = np.frombuffer(data, np.float64, 7)
        raster = cls.__new__(cls)
        raster.x0, raster.y0, raster.cell_m, raster.covered_m2, raster.twice_m2 = map(
            float, head[:5]
        )
        raster.ny, raster.nx = int(head[5]), int(head[6])
        at, cells = head.nbytes, raster.ny * raster.nx

        def take(dtype) -> np.ndarray:
            nonlocal at
            array = np.frombuffer(data, dtype, cells, at).reshape(raster.ny, raster.nx).copy()
            at += array.nbytes
            return array

        raster.inside, raster.count = take(np.bool_), take(np.uint8)
        raster.last_pass, raster.last_s = take(np.uint32), take(np.float32)
        return raster
