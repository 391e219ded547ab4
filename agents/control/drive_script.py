"""The manned tractor's scripted drive: rows with headland U-turns.

As in the paper's field test (section 4, Figure 15c): about 6 km/h along the
rows, and the driver speeds up in the headland turns. The script is a list of
segments of constant curvature; `ScriptedDriver` turns it into the tractor's
(u, r) second by second (the driver's steering lags a little, so curvature
changes over about a metre, not at once), and `drive_path` into a polyline
with speeds for `PurePursuit` when a tractor should drive it closed-loop.
"""

import math
from collections.abc import Iterator
from dataclasses import dataclass

from agents.control.kinematics import Pose, clamp, integrate_arc
from agents.control.reference import LeaderState
from agents.geo import wrap_angle

ROW_SPEED_MPS = 6.0 / 3.6  # the paper's "around 6 km/h"
TURN_SPEED_MPS = 2.2  # the driver speeds up in the headland (Figure 15c)


@dataclass(frozen=True)
class DriveSegment:
    kind: str  # 'row' or 'turn'
    length_m: float
    curvature_1pm: float  # + turns left (CCW), - right
    speed_mps: float
    row_index: int  # the row this segment is in, or the row a turn leaves


@dataclass
class FieldLayout:
    """Rows in UTM: the first row starts at origin and runs along row_heading_rad.

    Rows advance to `advance` ('right' or 'left') of the first row's heading,
    `row_spacing_m` apart (one value, or one per turn: a formation that loses
    a follower closes up).
    """

    origin_x: float
    origin_y: float
    row_heading_rad: float
    row_length_m: float
    rows: int
    row_spacing_m: float | list[float]
    advance: str = "right"
    turn_radius_m: float = 6.0
    row_speed_mps: float = ROW_SPEED_MPS
    turn_speed_mps: float = TURN_SPEED_MPS

    @classmethod
    def from_corners(
        cls,
        row_start: tuple[float, float],
        row_end: tuple[float, float],
        far_corner: tuple[float, float],
        row_spacing_m: float,
        turn_radius_m: float = 6.0,
    ) -> "FieldLayout":
        """A field given by its first row (start, end) and the far corner across the rows.

        As many rows as fit in the field's width, row_spacing_m apart.
        """
        heading = math.atan2(row_end[1] - row_start[1], row_end[0] - row_start[0])
        length_m = math.hypot(row_end[0] - row_start[0], row_end[1] - row_start[1])
        dx, dy = far_corner[0] - row_end[0], far_corner[1] - row_end[1]
        left_m = -math.sin(heading) * dx + math.cos(heading) * dy
        rows = int(abs(left_m) // row_spacing_m) + 1
        advance = "left" if left_m > 0 else "right"
        return cls(
            row_start[0],
            row_start[1],
            heading,
            length_m,
            rows,
            row_spacing_m,
            advance,
            turn_radius_m=turn_radius_m,
        )

    @property
    def start_pose(self) -> Pose:
        return Pose(self.origin_x, self.origin_y, self.row_heading_rad)

    def spacing_after_row(self, row_index: int) -> float:
        if isinstance(self.row_spacing_m, list):
            return self.row_spacing_m[min(row_index, len(self.row_spacing_m) - 1)]
        return self.row_spacing_m


def u_turn(spacing_m: float, radius_m: float, turn_sign: float) -> list[tuple[float, float]]:
    """(length, curvature) pieces of a 180° turn shifting the rows by spacing_m.

    Rows at least 2R apart: quarter circle, straight, quarter circle. Closer:
    a bulb turn, swinging out by φ first, with cos φ = (D + 2R) / 4R.
    """
    k = turn_sign / radius_m
    if spacing_m >= 2.0 * radius_m:
        quarter_m = 0.5 * math.pi * radius_m
        pieces = [(quarter_m, k), (spacing_m - 2.0 * radius_m, 0.0), (quarter_m, k)]
    else:
        phi = math.acos((spacing_m + 2.0 * radius_m) / (4.0 * radius_m))
        pieces = [(phi * radius_m, -k), ((math.pi + 2 * phi) * radius_m, k), (phi * radius_m, -k)]
    return [(length, curv) for length, curv in pieces if length > 1e-9]


def field_drive(layout: FieldLayout) -> list[DriveSegment]:
    """Boustrophedon: row, U-turn, row back, U-turn the other way, ..."""
    segments: list[DriveSegment] = []
    # Advancing right means the first turn is a right (clockwise) turn.
    turn_sign = -1.0 if layout.advance == "right" else 1.0
    for row in range(layout.rows):
        segments.append(DriveSegment("row", layout.row_length_m, 0.0, layout.row_speed_mps, row))
        if row == layout.rows - 1:
            break
        spacing_m = layout.spacing_after_row(row)
        for length_m, curvature in u_turn(spacing_m, layout.turn_radius_m, turn_sign):
            segments.append(DriveSegment("turn", length_m, curvature, layout.turn_speed_mps, row))
        turn_sign = -turn_sign
    return segments


class ScriptedDriver:
    """The manned tractor driven along segments: advance by dt, read the state."""

    def __init__(
        self,
        segments: list[DriveSegment],
        start: Pose,
        accel_mps2: float = 0.3,
        steer_length_m: float = 1.0,
    ) -> None:
        self.segments = segments
        self.pose = Pose(start.x, start.y, start.theta)
        self.accel_mps2 = accel_mps2
        self.steer_length_m = steer_length_m
        self.v = 0.0
        self.omega = 0.0
        self.s_m = 0.0  # arc length driven
        self._curvature = 0.0
        self._total_m = sum(seg.length_m for seg in segments)
        self._index = 0
        self._start_of_segment_m = 0.0
        self._ideal = Pose(start.x, start.y, start.theta)  # where the script says we are
        # A human driver's wander, set from outside each step (the realistic scenario):
        # how far left of the script's line he aims, and his speed over the script's.
        self.wander_left_m = 0.0
        self.speed_scale = 1.0

    @property
    def done(self) -> bool:
        return self.s_m >= self._total_m - 1e-6 and self.v <= 1e-3

    @property
    def segment(self) -> DriveSegment:
        return self.segments[min(self._index, len(self.segments) - 1)]

    @property
    def s_in_segment_m(self) -> float:
        """Arc length driven since the current segment began."""
        return self.s_m - self._start_of_segment_m

    @property
    def state(self) -> LeaderState:
        return LeaderState(self.pose.x, self.pose.y, self.pose.theta, self.v, self.omega)

    def command(self, dt: float, pose: Pose | None = None) -> tuple[float, float]:
        """The driver's (u, r) for the next dt seconds; the script advances by dt.

        `pose` is where the tractor really is, when it is a simulated vehicle
        of its own; without it the driver trusts its own dead reckoning.
        """
        if pose is not None:
            self.pose = Pose(pose.x, pose.y, pose.theta)
        self._advance_segment()
        remaining_m = max(0.0, self._total_m - self.s_m)
        wanted_mps = self.segment.speed_mps * self.speed_scale
        target = min(wanted_mps, math.sqrt(2.0 * self.accel_mps2 * remaining_m))
        step = self.accel_mps2 * dt
        self.v = clamp(target, self.v - step, self.v + step) if remaining_m > 1e-6 else 0.0
        ds = self.v * dt
        # Steering lag per metre driven: the turn's shape does not depend on speed.
        blend = 1.0 - math.exp(-ds / self.steer_length_m) if ds > 0.0 else 0.0
        self._curvature += (self.segment.curvature_1pm - self._curvature) * blend
        self.omega = self.v * (self._curvature + self._line_correction())
        self._advance_ideal(ds)
        self.s_m += ds
        return self.v, self.omega

    def _advance_ideal(self, ds: float) -> None:
        """Move the script's own pose ds along, splitting at segment ends."""
        index, start_m, s_m = self._index, self._start_of_segment_m, self.s_m
        while ds > 1e-12:
            seg = self.segments[index]
            left_in_seg = start_m + seg.length_m - s_m
            last = index == len(self.segments) - 1
            piece = ds if last else min(ds, max(left_in_seg, 0.0))
            self._ideal = integrate_arc(self._ideal, piece, piece * seg.curvature_1pm, 1.0)
            ds -= piece
            s_m += piece
            if ds > 1e-12:
                start_m += seg.length_m
                index += 1

    def _line_correction(self) -> float:
        """Curvature a driver adds to get back on the script's line.

        Weak (a few metres to settle), so a turn keeps its lagged, human
        shape, but the tractor ends each turn on its next row.
        """
        ideal, pose = self._ideal, self.pose
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        left_m = -s * (ideal.x - pose.x) + c * (ideal.y - pose.y) + self.wander_left_m
        heading_rad = wrap_angle(ideal.theta - pose.theta)
        return 0.08 * left_m + 0.6 * heading_rad

    def step(self, dt: float) -> LeaderState:
        """Drive the scripted tractor itself (an ideal unicycle) for dt."""
        u, r = self.command(dt)
        self.pose = integrate_arc(self.pose, u, r, dt)
        return self.state

    def _advance_segment(self) -> None:
        while (
            self._index < len(self.segments) - 1
            and self.s_m >= self._start_of_segment_m + self.segments[self._index].length_m
        ):
            self._start_of_segment_m += self.segments[self._index].length_m
            self._index += 1


def drive_poses(
    segments: list[DriveSegment], start: Pose, spacing_m: float = 0.5
) -> Iterator[tuple[Pose, float]]:
    """Poses every spacing_m along the segments' exact geometry, with the speed there."""
    pose = Pose(start.x, start.y, start.theta)
    yield pose, segments[0].speed_mps if segments else 0.0
    for seg in segments:
        steps = max(1, math.ceil(seg.length_m / spacing_m))
        for _ in range(steps):
            ds = seg.length_m / steps
            pose = integrate_arc(pose, ds, ds * seg.curvature_1pm, 1.0)
            yield pose, seg.speed_mps


def drive_path(
    segments: list[DriveSegment], start: Pose, spacing_m: float = 0.5
) -> tuple[list[tuple[float, float]], list[float | None]]:
    """The drive as a polyline and per-waypoint speeds, for `PurePursuit`."""
    path: list[tuple[float, float]] = []
    speeds: list[float | None] = []
    for pose, speed in drive_poses(segments, start, spacing_m):
        path.append((pose.x, pose.y))
        speeds.append(speed)
    return path, speeds
