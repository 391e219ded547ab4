"""Pure pursuit along a polyline in UTM metres, with a curvature-aware speed profile.

The robot aims at a point `lookahead_m` ahead of its projection on the path.
The projection only moves forward and is searched in a window ahead of the
last one, so the two legs of a headland U-turn (a few metres apart) are never
confused. The speed profile slows for sharp curvature (yaw-rate and lateral
acceleration limits) and brakes to arrive at the last point.
"""

import bisect
import math

from agents.control.kinematics import Pose, clamp
from agents.geo import wrap_angle

_MAX_LATERAL_ACCEL_MPS2 = 0.6
_YAW_MARGIN = 0.8  # plan curves at 80 % of the yaw-rate limit, keep the rest for feedback
_TURN_AROUND_SPEED_MPS = 0.3  # creep speed while swinging round to a target behind
_MIN_APPROACH_SPEED_MPS = 0.2  # so the braking profile still reaches the end
_SEARCH_AHEAD_FACTOR = 3.0  # projection window, in lookaheads


def _dedup(
    path_xy: list[tuple[float, float]], speeds: list[float | None]
) -> tuple[list[tuple[float, float]], list[float]]:
    """Drop repeated points; a repeated point's speed cap applies from its last copy."""
    points: list[tuple[float, float]] = []
    caps: list[float] = []
    for (x, y), speed in zip(path_xy, speeds, strict=True):
        cap = math.inf if speed is None else float(speed)
        if points and math.hypot(x - points[-1][0], y - points[-1][1]) <= 1e-6:
            caps[-1] = cap
            continue
        points.append((float(x), float(y)))
        caps.append(cap)
    return points, caps


class PurePursuit:
    """Track a polyline; `command(pose)` gives (u m/s, r rad/s)."""

    def __init__(
        self,
        path_xy: list[tuple[float, float]],
        max_speed_mps: float,
        lookahead_m: float = 3.0,
        arrival_tolerance_m: float = 0.5,
        speeds: list[float | None] | None = None,
        max_yaw_rate_rps: float = 0.6,
        max_accel_mps2: float = 0.8,
    ) -> None:
        if speeds is not None and len(speeds) != len(path_xy):
            raise ValueError("speeds must have one entry per waypoint")
        points, caps = _dedup(path_xy, speeds or [None] * len(path_xy))
        if not points:
            raise ValueError("a path needs at least one point")
        self.max_speed_mps = max_speed_mps
        self.lookahead_m = lookahead_m
        self.arrival_tolerance_m = arrival_tolerance_m
        self.max_yaw_rate_rps = max_yaw_rate_rps
        self.max_accel_mps2 = max_accel_mps2
        # Speed cap of the segment that starts at each point (the last one unused).
        self._segment_caps_mps = [min(cap, max_speed_mps) for cap in caps]
        self._points = points
        self._s_m: list[float] = []
        self._profile_mps: list[float] = []
        self._s_proj_m = 0.0
        self._located = False
        self._cross_track_m = 0.0
        self._done = False
        if len(points) >= 2:
            self._build(points)

    # --- geometry -------------------------------------------------------------

    def _build(self, points: list[tuple[float, float]]) -> None:
        if len(self._segment_caps_mps) != len(points):  # a lone point became a go-to
            self._segment_caps_mps = [self._segment_caps_mps[0]] * len(points)
        self._points = points
        self._s_m = [0.0]
        for (x0, y0), (x1, y1) in zip(points, points[1:], strict=False):
            self._s_m.append(self._s_m[-1] + math.hypot(x1 - x0, y1 - y0))
        self._profile_mps = self._speed_profile()

    @property
    def length_m(self) -> float:
        return self._s_m[-1] if self._s_m else 0.0

    def _segment_heading(self, i: int) -> float:
        (x0, y0), (x1, y1) = self._points[i], self._points[i + 1]
        return math.atan2(y1 - y0, x1 - x0)

    def _vertex_curvature(self, i: int) -> float:
        """Curvature felt at an inner vertex: turning angle over the arc it is spread on."""
        turn_rad = abs(wrap_angle(self._segment_heading(i) - self._segment_heading(i - 1)))
        mean_seg_m = 0.5 * (self._s_m[i + 1] - self._s_m[i - 1])
        # A sharp corner between long segments is cut on a radius of about a lookahead.
        return turn_rad / max(min(self.lookahead_m, mean_seg_m), 0.1)

    def _speed_profile(self) -> list[float]:
        """Speed allowed at each vertex: caps, curvature, then braking backwards."""
        n = len(self._points)
        seg = self._segment_caps_mps
        cap = [seg[0]] + [min(seg[i - 1], seg[i]) for i in range(1, n)]
        for i in range(1, n - 1):
            kappa = self._vertex_curvature(i)
            if kappa > 1e-9:
                yaw_cap = _YAW_MARGIN * self.max_yaw_rate_rps / kappa
                cap[i] = min(cap[i], yaw_cap, math.sqrt(_MAX_LATERAL_ACCEL_MPS2 / kappa))
        cap[-1] = 0.0
        brake_mps2 = 0.5 * self.max_accel_mps2
        for i in range(n - 2, -1, -1):
            ds = self._s_m[i + 1] - self._s_m[i]
            cap[i] = min(cap[i], math.sqrt(cap[i + 1] ** 2 + 2.0 * brake_mps2 * ds))
        return cap

    def _point_at(self, s_m: float) -> tuple[float, float]:
        """The path point at arc length s_m; beyond the end, on the last segment's extension."""
        n = len(self._points)
        i = min(max(bisect.bisect_right(self._s_m, s_m) - 1, 0), n - 2)
        (x0, y0), (x1, y1) = self._points[i], self._points[i + 1]
        seg_m = self._s_m[i + 1] - self._s_m[i]
        f = (s_m - self._s_m[i]) / seg_m
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0)

    def _speed_at(self, s_m: float) -> float:
        """Within a segment: its cap, accelerating out of the last vertex, braking for the next."""
        n = len(self._points)
        i = min(max(bisect.bisect_right(self._s_m, s_m) - 1, 0), n - 2)
        a_mps2 = 0.5 * self.max_accel_mps2
        since_m = max(0.0, s_m - self._s_m[i])
        until_m = max(0.0, self._s_m[i + 1] - s_m)
        leaving = math.sqrt(self._profile_mps[i] ** 2 + 2.0 * a_mps2 * since_m)
        arriving = math.sqrt(self._profile_mps[i + 1] ** 2 + 2.0 * a_mps2 * until_m)
        return min(self._segment_caps_mps[i], leaving, arriving)

    def _project(self, x: float, y: float, first: int, last: int) -> tuple[float, float]:
        """(arc length, signed distance, left positive) of the nearest point on segments."""
        best = (math.inf, 0.0, 0.0)
        for i in range(first, last + 1):
            (x0, y0), (x1, y1) = self._points[i], self._points[i + 1]
            dx, dy = x1 - x0, y1 - y0
            seg_m = self._s_m[i + 1] - self._s_m[i]
            f = clamp(((x - x0) * dx + (y - y0) * dy) / (seg_m * seg_m), 0.0, 1.0)
            px, py = x0 + f * dx, y0 + f * dy
            dist = math.hypot(x - px, y - py)
            if dist < best[0]:
                side = 1.0 if dx * (y - y0) - dy * (x - x0) >= 0.0 else -1.0
                best = (dist, self._s_m[i] + f * seg_m, side * dist)
        return best[1], best[2]

    def _locate(self, x: float, y: float) -> None:
        n_seg = len(self._points) - 1
        if not self._located:
            first, last = 0, n_seg - 1  # first call: the whole path
            self._located = True
        else:
            first = max(bisect.bisect_right(self._s_m, self._s_proj_m) - 1, 0)
            window_end_m = self._s_proj_m + _SEARCH_AHEAD_FACTOR * self.lookahead_m
            last = min(bisect.bisect_right(self._s_m, window_end_m) - 1, n_seg - 1)
            first = min(first, n_seg - 1)
        s_m, signed_m = self._project(x, y, first, max(first, last))
        self._s_proj_m = max(self._s_proj_m, s_m)
        self._cross_track_m = signed_m

    # --- control --------------------------------------------------------------

    def command(self, pose: Pose) -> tuple[float, float]:
        """(u, r) that steers the robot along the path; (0, 0) once done."""
        if len(self._points) == 1:  # a lone point: drive from where we are
            self._build([(pose.x, pose.y), self._points[0]])
        end_x, end_y = self._points[-1]
        dist_end_m = math.hypot(end_x - pose.x, end_y - pose.y)
        if self._done or dist_end_m <= self.arrival_tolerance_m:
            self._done = True
            self._s_proj_m = self.length_m
            return 0.0, 0.0
        self._locate(pose.x, pose.y)
        if self._s_proj_m >= self.length_m - 1e-6:
            target = (end_x, end_y)  # past the end but not there: aim at the point itself
        else:
            target = self._point_at(self._s_proj_m + self.lookahead_m)
        u_mps = self._target_speed(dist_end_m)
        return self._steer(pose, target, u_mps)

    def _target_speed(self, dist_end_m: float) -> float:
        u_mps = self._speed_at(min(self._s_proj_m, self.length_m))
        # Braking on the straight-line distance too, in case the projection lags.
        u_mps = min(u_mps, math.sqrt(self.max_accel_mps2 * dist_end_m))
        return max(u_mps, _MIN_APPROACH_SPEED_MPS)

    def _steer(self, pose: Pose, target: tuple[float, float], u_mps: float) -> tuple[float, float]:
        dx, dy = target[0] - pose.x, target[1] - pose.y
        dist_m = max(math.hypot(dx, dy), 1e-6)
        alpha_rad = wrap_angle(math.atan2(dy, dx) - pose.theta)
        r_max = self.max_yaw_rate_rps
        if abs(alpha_rad) > 0.5 * math.pi:
            # Target behind: swing round on a tight circle at creep speed rather
            # than pivoting on the spot or reversing blind.
            return min(u_mps, _TURN_AROUND_SPEED_MPS), math.copysign(r_max, alpha_rad)
        kappa = 2.0 * math.sin(alpha_rad) / dist_m
        if abs(kappa) * u_mps > r_max:
            u_mps = r_max / abs(kappa)  # keep the curvature, slow down
        return u_mps, kappa * u_mps

    @property
    def done(self) -> bool:
        return self._done

    @property
    def progress(self) -> float:
        if self.length_m <= 0.0:
            return 1.0 if self._done else 0.0
        return clamp(self._s_proj_m / self.length_m, 0.0, 1.0)

    @property
    def current_segment(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The ends of the path segment the robot is on (by its projection), or None."""
        if len(self._points) < 2 or self._done:
            return None
        i = bisect.bisect_right(self._s_m, self._s_proj_m) - 1
        i = min(max(i, 0), len(self._points) - 2)
        return self._points[i], self._points[i + 1]

    @property
    def cross_track_error_m(self) -> float:
        """Signed distance to the path at the robot's projection, left of the path positive."""
        return self._cross_track_m
