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

from agents.control.reference import (
    LeaderState,
    RefPose,
    body_offset,
    check_mode,
    reference_pose,
    to_body,
)
from agents.geo import wrap_angle

MIRROR = {"left": "right", "right": "left", "back": "back"}


@dataclass
class TurnSettings:
    # Curvature, not yaw rate: a headland turn is tight (R of 5-12 m), a curved
    # row is not (R = 50 m: keep the slot in the tractor's frame, with v(1 ± λ/R)).
    onset_curvature_1pm: float = 1.0 / 20.0  # the driver is steering into a headland turn
    onset_heading_rad: float = math.radians(15.0)
    end_curvature_1pm: float = 1.0 / 40.0
    curvature_min_speed_mps: float = 0.3  # below this, read curvature as yaw rate over this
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
        steady = abs(self._curvature(leader)) < st.end_curvature_1pm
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
        curvature = abs(self._curvature(leader))
        steering = curvature > st.onset_curvature_1pm
        self._onset_count = self._onset_count + 1 if steering else 0
        # One sample is enough: a false start costs nothing (the slot in the
        # row's frame and in the tractor's differ by λ times a tiny angle).
        if self._onset_count >= 1 or abs(deviation) > st.onset_heading_rad:
            self.in_turn = True
            self._steady_s = self._steady_m = 0.0
            return "turn_started"
        if not steering:
            # Follow the row's heading slowly, so it ignores noise but not a bend.
            gain = min(1.0, dt / st.row_heading_tau_s)
            assert self.row_heading_rad is not None
            self.row_heading_rad = wrap_angle(self.row_heading_rad + gain * deviation)
        return None

    def _curvature(self, leader: LeaderState) -> float:
        return leader.omega / max(abs(leader.v), self.settings.curvature_min_speed_mps)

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


def _smoothstep(tau: float) -> tuple[float, float]:
    """s(τ) = 3τ² − 2τ³ and ds/dτ: starts and ends at rest."""
    tau = min(max(tau, 0.0), 1.0)
    return 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2


@dataclass
class _Transition:
    """The jump between the old and new slot, decaying to zero (cubic Hermite).

    In world coordinates: used where the slot changes frame (entering and
    leaving a headland turn), and where the old slot's velocity must carry on.
    """

    jump: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, theta
    jump_rate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration_s: float = 0.0
    elapsed_s: float = 0.0

    @property
    def active(self) -> bool:
        return self.elapsed_s < self.duration_s

    def apply(self, leader: LeaderState, base: RefPose) -> RefPose:
        if not self.active:
            return base
        t, big_t = self.elapsed_s / self.duration_s, self.duration_s
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        d00, d10 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1
        pairs = list(zip(self.jump, self.jump_rate, strict=True))
        ox, oy, oth = (j * h00 + big_t * jr * h10 for j, jr in pairs)
        rx, ry, rth = ((j * d00 + big_t * jr * d10) / big_t for j, jr in pairs)
        return RefPose(
            base.x + ox,
            base.y + oy,
            wrap_angle(base.theta + oth),
            base.vx + rx,
            base.vy + ry,
            base.omega + rth,
        )


@dataclass
class _PolarBlend:
    """From one slot in the tractor's frame to another, at (nearly) constant distance.

    Follow-me to right: the slot swings round the tractor through back-right
    at λ instead of cutting the corner, where it would pass 5 m from it.
    """

    rho_m: float = 0.0  # where the old slot was, in the leader's frame
    phi_rad: float = 0.0
    heading_rad: float = 0.0  # old slot heading minus leader heading
    duration_s: float = 0.0
    elapsed_s: float = 0.0

    @property
    def active(self) -> bool:
        return self.elapsed_s < self.duration_s

    def apply(self, leader: LeaderState, base: RefPose) -> RefPose:
        if not self.active:
            return base
        s, ds_dtau = _smoothstep(self.elapsed_s / self.duration_s)
        s_rate = ds_dtau / self.duration_s
        here = self._point(leader, base, s)
        ahead = self._point(leader, base, min(s + 1e-4, 1.0))
        per_s = max(min(s + 1e-4, 1.0) - s, 1e-9)
        # The blended point rides on the leader like a body point, plus its own swing.
        forward_m, left_m = to_body(leader.x, leader.y, leader.theta, here[0], here[1])
        along = leader.v - leader.omega * left_m
        across = leader.omega * forward_m
        c, si = math.cos(leader.theta), math.sin(leader.theta)
        vx = c * along - si * across + s_rate * (ahead[0] - here[0]) / per_s
        vy = si * along + c * across + s_rate * (ahead[1] - here[1]) / per_s
        heading_gap = wrap_angle(base.theta - leader.theta)
        d_heading = wrap_angle(heading_gap - self.heading_rad)
        theta = wrap_angle(leader.theta + self.heading_rad + s * d_heading)
        return RefPose(here[0], here[1], theta, vx, vy, base.omega + s_rate * d_heading)

    def _point(self, leader: LeaderState, base: RefPose, s: float) -> tuple[float, float]:
        new_f, new_l = to_body(leader.x, leader.y, leader.theta, base.x, base.y)
        rho = self.rho_m + s * (math.hypot(new_f, new_l) - self.rho_m)
        phi = self.phi_rad + s * wrap_angle(math.atan2(new_l, new_f) - self.phi_rad)
        forward_m, left_m = rho * math.cos(phi), rho * math.sin(phi)
        c, si = math.cos(leader.theta), math.sin(leader.theta)
        return leader.x + c * forward_m - si * left_m, leader.y + si * forward_m + c * left_m


@dataclass
class BlendSettings:
    min_s: float = 3.0
    max_s: float = 40.0
    speed_share: float = 0.8  # of the robot's margin over the leader, for moving between slots
    # ... but at least this: when the leader is at (or over) the robot's limit,
    # the slot still moves and the controller copes with saturation.
    min_relative_speed_mps: float = 0.5

    def duration_s(self, distance_m: float, margin_mps: float) -> float:
        relative_mps = max(self.speed_share * margin_mps, self.min_relative_speed_mps)
        # A smoothstep peaks at 1.5 times its mean rate.
        return min(max(1.5 * distance_m / relative_mps, self.min_s), self.max_s)


LEADER_FRAME_KINDS = ("body", "trail")


@dataclass
class SlotPlanner:
    """The default follower's reference: slot pose and its velocity, blended across changes."""

    keep_field_side: bool = True
    # Through headland turns, translate with the tractor instead of riding in its frame.
    plan_turns: bool = True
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
        self._transition: _Transition | _PolarBlend = _Transition()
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
            self._switch(leader, new_spec, margin_mps, keep_rate=event != "turn_started")
        return self.slot_pose(leader)

    def slot_pose(self, leader: LeaderState) -> RefPose:
        """The current slot applied to a leader state, without advancing time."""
        assert self.spec is not None, "call reference() first"
        return self._transition.apply(leader, self._evaluate(self.spec, leader))

    def _next_spec(
        self, leader: LeaderState, mode: str, lambda_m: float, event: str | None
    ) -> SlotSpec:
        if self._commanded is None or self._commanded[0] != mode:
            self.flipped = False  # a new mode from the farmer or the field edge
        self._commanded = (mode, lambda_m)
        if mode == "back":
            return SlotSpec("trail", mode, lambda_m)
        if event == "u_turn_done" and self.keep_field_side and self.plan_turns:
            self.flipped = not self.flipped
        eff = self.effective_mode
        if self.turns.in_turn and self.plan_turns:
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

    def _switch(
        self, leader: LeaderState, new_spec: SlotSpec, margin_mps: float, keep_rate: bool
    ) -> None:
        """Blend from where the slot is now (mid-blend included) to the new spec."""
        old = self.slot_pose(leader)
        assert self.spec is not None
        both_in_leader_frame = self.spec.kind in LEADER_FRAME_KINDS and (
            new_spec.kind in LEADER_FRAME_KINDS
        )
        self.spec = new_spec
        new = self._evaluate(new_spec, leader)
        if both_in_leader_frame:
            self._transition = self._polar(leader, old, new, margin_mps)
            return
        jump = (old.x - new.x, old.y - new.y, wrap_angle(old.theta - new.theta))
        # Entering a turn the old slot's velocity (v ± λω, already off as the
        # driver steers in) is the wrong thing to carry on; elsewhere keep it.
        rate = (
            (old.vx - new.vx, old.vy - new.vy, old.omega - new.omega)
            if keep_rate
            else (
                0.0,
                0.0,
                0.0,
            )
        )
        duration_s = self.blend.duration_s(math.hypot(jump[0], jump[1]), margin_mps)
        self._transition = _Transition(jump, rate, duration_s)

    def _polar(
        self, leader: LeaderState, old: RefPose, new: RefPose, margin_mps: float
    ) -> _PolarBlend:
        old_f, old_l = to_body(leader.x, leader.y, leader.theta, old.x, old.y)
        new_f, new_l = to_body(leader.x, leader.y, leader.theta, new.x, new.y)
        rho0, phi0 = math.hypot(old_f, old_l), math.atan2(old_l, old_f)
        rho1, phi1 = math.hypot(new_f, new_l), math.atan2(new_l, new_f)
        arc_m = math.hypot(rho1 - rho0, 0.5 * (rho0 + rho1) * wrap_angle(phi1 - phi0))
        duration_s = self.blend.duration_s(arc_m, margin_mps)
        heading = wrap_angle(old.theta - leader.theta)
        return _PolarBlend(rho0, phi0, heading, duration_s)
