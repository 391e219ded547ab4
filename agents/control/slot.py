"""Where the follower's slot is, moment by moment: the reference for the default controller.

Three ways to place the slot relative to the leader:

- `body`: equation (3), a point fixed in the tractor's frame (left/right).
- `world`: the tractor's position plus a fixed world vector. Used through
  headland U-turns: the follower then drives a copy of the tractor's turn,
  shifted sideways, at the tractor's own speed. A slot fixed in the tractor's
  frame would need v·(1 + λ/R) on the outside of the turn (4.8 m/s for λ = 7 m,
  R = 6 m at 2.2 m/s) and would run backwards on the inside when R < λ.
  After the turn the vector is read again in the tractor's frame, so the
  follower stays on the same side of the field (the unworked side), as
  echelon mowers do: right on the way up is left on the way back.
- `trail`: λ metres of arc behind the tractor on its own recorded track
  (follow-me on the road: the robot drives where the tractor drove instead
  of cutting corners as equation (3)'s back point does).

Every change of slot (mode switch at the field edge, turn start and end, a
new λ from the formation) is blended: the jump in position, heading and
velocity between the old and the new slot decays to zero along a cubic
Hermite curve, so the reference and its velocity never jump.
"""

import math
from collections import deque
from dataclasses import dataclass, field

from agents.control.reference import LeaderState, RefPose, body_offset, check_mode, reference_pose
from agents.geo import wrap_angle

MIRROR = {"left": "right", "right": "left", "back": "back"}


@dataclass
class TurnSettings:
    onset_yaw_rps: float = 0.025  # the driver has started steering (a false start is harmless)
    onset_heading_rad: float = math.radians(8.0)
    end_yaw_rps: float = 0.06
    u_turn_tolerance_rad: float = math.radians(20.0)
    aborted_s: float = 1.5  # steady and back on the row's heading this long: no turn after all
    # Steady this far on a new heading: a corner, not a U-turn. Longer than the
    # straight in the middle of a wide headland turn (rows 2R + 16 m apart).
    corner_m: float = 30.0
    row_heading_tau_s: float = 2.0


class TurnDetector:
    """Row or headland turn, from the leader's heading and yaw rate alone."""

    def __init__(self, settings: TurnSettings | None = None) -> None:
        self.settings = settings or TurnSettings()
        self.reset()

    def reset(self) -> None:
        self.row_heading_rad: float | None = None
        self.in_turn = False
        self.deviation_rad = 0.0  # leader heading minus the row's
        self._onset_count = 0
        self._steady_s = 0.0
        self._steady_m = 0.0

    def update(self, leader: LeaderState, dt: float) -> str | None:
        """'turn_started', 'u_turn_done', 'turn_done' or None."""
        st = self.settings
        if self.row_heading_rad is None:
            self.row_heading_rad = leader.theta
        self.deviation_rad = deviation = wrap_angle(leader.theta - self.row_heading_rad)
        if not self.in_turn:
            return self._watch_row(leader, deviation, dt)
        steady = abs(leader.omega) < st.end_yaw_rps
        self._steady_s = self._steady_s + dt if steady else 0.0
        self._steady_m = self._steady_m + abs(leader.v) * dt if steady else 0.0
        if steady and abs(wrap_angle(deviation - math.pi)) < st.u_turn_tolerance_rad:
            return self._finish(leader, "u_turn_done")
        back_on_row = abs(deviation) < st.onset_heading_rad and self._steady_s >= st.aborted_s
        if back_on_row or self._steady_m >= st.corner_m:
            return self._finish(leader, "turn_done")
        return None

    def _watch_row(self, leader: LeaderState, deviation: float, dt: float) -> str | None:
        st = self.settings
        steering = abs(leader.omega) > st.onset_yaw_rps
        self._onset_count = self._onset_count + 1 if steering else 0
        # Two samples in a row, so one noisy yaw-rate reading does not start a turn.
        if self._onset_count >= 2 or abs(deviation) > st.onset_heading_rad:
            self.in_turn = True
            self._steady_s = self._steady_m = 0.0
            return "turn_started"
        if abs(leader.omega) < st.end_yaw_rps:
            # Follow the row's heading slowly, so it ignores noise but not a bend.
            gain = min(1.0, dt / st.row_heading_tau_s)
            assert self.row_heading_rad is not None
            self.row_heading_rad = wrap_angle(self.row_heading_rad + gain * deviation)
        return None

    def _finish(self, leader: LeaderState, event: str) -> str:
        self.in_turn = False
        self._onset_count = 0
        self.row_heading_rad = leader.theta
        self.deviation_rad = 0.0
        return event


class Trail:
    """The leader's recorded track, for follow-me (`trail` slots)."""

    def __init__(self, keep_m: float = 300.0, spacing_m: float = 0.2) -> None:
        self.keep_m = keep_m
        self.spacing_m = spacing_m
        self._points: deque[tuple[float, float, float, float]] = deque()  # s, x, y, theta
        self._s_m = 0.0

    def reset(self) -> None:
        self._points.clear()
        self._s_m = 0.0

    def add(self, leader: LeaderState) -> None:
        if self._points:
            _, x0, y0, _ = self._points[-1]
            step_m = math.hypot(leader.x - x0, leader.y - y0)
            if step_m < self.spacing_m:
                return
            self._s_m += step_m
        self._points.append((self._s_m, leader.x, leader.y, leader.theta))
        while self._points and self._s_m - self._points[0][0] > self.keep_m:
            self._points.popleft()

    def behind(self, leader: LeaderState, lambda_m: float) -> RefPose:
        """The point λ of arc behind the leader, heading along the track."""
        # Arc from the newest trail point to the leader itself counts too.
        if not self._points:
            return reference_pose(leader, "back", lambda_m)
        s_last, x_last, y_last, _ = self._points[-1]
        s_target = s_last + math.hypot(leader.x - x_last, leader.y - y_last) - lambda_m
        s_first, x0, y0, th0 = self._points[0]
        speed = leader.v
        if s_target <= s_first:  # track too short: extend it straight back
            back_m = s_first - s_target
            x, y, th = x0 - back_m * math.cos(th0), y0 - back_m * math.sin(th0), th0
            return RefPose(x, y, th, speed * math.cos(th), speed * math.sin(th), 0.0)
        return self._interpolate(s_target, speed)

    def _interpolate(self, s_target: float, speed: float) -> RefPose:
        points = self._points
        lo, hi = 0, len(points) - 1
        while hi - lo > 1:  # binary search on arc length
            mid = (lo + hi) // 2
            if points[mid][0] <= s_target:
                lo = mid
            else:
                hi = mid
        s0, x0, y0, th0 = points[lo]
        s1, x1, y1, th1 = points[hi] if hi != lo else points[lo]
        f = 0.0 if s1 <= s0 else min(1.0, (s_target - s0) / (s1 - s0))
        th = wrap_angle(th0 + f * wrap_angle(th1 - th0))
        ds = max(s1 - s0, 1e-6)
        kappa = wrap_angle(th1 - th0) / ds
        x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        return RefPose(x, y, th, speed * math.cos(th), speed * math.sin(th), kappa * speed)


@dataclass
class SlotSpec:
    kind: str  # 'body', 'world' or 'trail'
    mode: str
    lambda_m: float
    world_offset: tuple[float, float] = (0.0, 0.0)


@dataclass
class _Transition:
    """The jump between the old and new slot, decaying to zero (cubic Hermite)."""

    jump: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, theta
    jump_rate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration_s: float = 0.0
    elapsed_s: float = 0.0

    def value(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        if self.duration_s <= 0.0 or self.elapsed_s >= self.duration_s:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        t, big_t = self.elapsed_s / self.duration_s, self.duration_s
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        d00, d10 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1
        offset = tuple(
            j * h00 + big_t * jr * h10 for j, jr in zip(self.jump, self.jump_rate, strict=True)
        )
        rate = tuple(
            (j * d00 + big_t * jr * d10) / big_t
            for j, jr in zip(self.jump, self.jump_rate, strict=True)
        )
        return offset, rate

    @property
    def active(self) -> bool:
        return self.elapsed_s < self.duration_s


@dataclass
class BlendSettings:
    min_s: float = 3.0
    max_s: float = 30.0
    # The slot may move relative to the leader at about this much speed,
    # whatever margin the robot has left (the controller copes with the rest).
    min_relative_speed_mps: float = 0.7


@dataclass
class SlotPlanner:
    """The default follower's reference: slot pose and its velocity, blended across changes."""

    keep_field_side: bool = True
    blend: BlendSettings = field(default_factory=BlendSettings)
    turns: TurnDetector = field(default_factory=TurnDetector)
    trail: Trail = field(default_factory=Trail)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.turns.reset()
        self.trail.reset()
        self.spec: SlotSpec | None = None
        self.flipped = False  # after an odd number of U-turns the side reads mirrored
        self._commanded: tuple[str, float] | None = None
        self._transition = _Transition()
        self.last_event: str | None = None

    @property
    def effective_mode(self) -> str:
        mode = self._commanded[0] if self._commanded else "back"
        return MIRROR[mode] if self.flipped else mode

    @property
    def blending(self) -> bool:
        return self._transition.active

    def reference(
        self, leader: LeaderState, mode: str, lambda_m: float, dt: float, margin_mps: float
    ) -> RefPose:
        """Advance by dt and give the slot pose for this instant."""
        check_mode(mode)
        self.trail.add(leader)
        self._transition.elapsed_s += dt
        event = self.turns.update(leader, dt)
        self.last_event = event
        new_spec = self._next_spec(leader, mode, lambda_m, event)
        if self.spec is None:
            self.spec = new_spec
        elif new_spec != self.spec:
            self._switch(leader, new_spec, margin_mps)
        return self.slot_pose(leader)

    def slot_pose(self, leader: LeaderState) -> RefPose:
        """The current slot applied to a leader state, without advancing time."""
        assert self.spec is not None, "call reference() first"
        base = self._evaluate(self.spec, leader)
        (ox, oy, oth), (rx, ry, rth) = self._transition.value()
        return RefPose(
            base.x + ox,
            base.y + oy,
            wrap_angle(base.theta + oth),
            base.vx + rx,
            base.vy + ry,
            base.omega + rth,
        )

    def _next_spec(
        self, leader: LeaderState, mode: str, lambda_m: float, event: str | None
    ) -> SlotSpec:
        if self._commanded is None or self._commanded[0] != mode:
            self.flipped = False  # a new mode from the farmer or the field edge
        self._commanded = (mode, lambda_m)
        if mode == "back":
            return SlotSpec("trail", mode, lambda_m)
        if event == "u_turn_done" and self.keep_field_side:
            self.flipped = not self.flipped
        eff = self.effective_mode
        if self.turns.in_turn:
            return SlotSpec("world", eff, lambda_m, self._row_offset(eff, lambda_m))
        return SlotSpec("body", eff, lambda_m)

    def _row_offset(self, mode: str, lambda_m: float) -> tuple[float, float]:
        """The side slot as a world vector, square to the row the leader just left."""
        forward_m, left_m = body_offset(mode, lambda_m)
        theta = self.turns.row_heading_rad or 0.0
        c, s = math.cos(theta), math.sin(theta)
        return c * forward_m - s * left_m, s * forward_m + c * left_m

    def _evaluate(self, spec: SlotSpec, leader: LeaderState) -> RefPose:
        if spec.kind == "trail":
            return self.trail.behind(leader, spec.lambda_m)
        if spec.kind == "body":
            return reference_pose(leader, spec.mode, spec.lambda_m)
        wx, wy = spec.world_offset
        c, s = math.cos(leader.theta), math.sin(leader.theta)
        return RefPose(
            leader.x + wx, leader.y + wy, leader.theta, leader.v * c, leader.v * s, leader.omega
        )

    def _switch(self, leader: LeaderState, new_spec: SlotSpec, margin_mps: float) -> None:
        old = self.slot_pose(leader)  # includes what is left of the last transition
        assert self.spec is not None
        self.spec = new_spec
        new = self._evaluate(new_spec, leader)
        jump = (old.x - new.x, old.y - new.y, wrap_angle(old.theta - new.theta))
        rate = (old.vx - new.vx, old.vy - new.vy, old.omega - new.omega)
        distance_m = math.hypot(jump[0], jump[1])
        relative_mps = max(margin_mps, self.blend.min_relative_speed_mps)
        duration_s = min(max(1.5 * distance_m / relative_mps, self.blend.min_s), self.blend.max_s)
        self._transition = _Transition(jump, rate, duration_s, 0.0)
