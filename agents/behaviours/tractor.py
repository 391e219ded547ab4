"""The manned tractor: a (simulated) driver, its pose streamed to followers.

States: idle, driving. In simulation the driver is scripted
(agents.control.drive_script): from the yard to the demo field, then rows
with headland U-turns at about 6 km/h, faster in the turns as the paper
observed, over and over. With a real GNSS receiver (--gnss) there is no
script: the state follows the measured speed. Either way the tractor streams
its pose at 10 Hz to every follower that subscribed (docs/protocol.md, m2m).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from shapely.geometry import Point, Polygon

from agents import demo_farm
from agents.behaviours.base import StateMachine, fix_fields
from agents.behaviours.common import XY
from agents.control.drive_script import FieldLayout, drive_path, field_drive
from agents.control.kinematics import Pose
from agents.control.pure_pursuit import PurePursuit
from agents.geo import UtmFrame, wrap_angle
from agents.hardware.interface import NO_FIX, Fix
from agents.m2m import M2MSocket, Message, PoseStreamer
from agents.protocol import DRIVING, IDLE

ROAD_SPEED_MPS = 2.5
# Two 7 m strips a pass: the tractor's and that of a follower at the paper's λ = 7 m.
ROW_SPACING_M = 14.0
MOVING_MPS = 0.3  # a real tractor slower than this counts as standing
NEAR_DEMO_FARM_M = 2000.0
ROW_ALIGNED_RAD = math.radians(10.0)  # nearer the rows' heading than this: on a row


class TractorDrive:
    """The scripted driver's plan: a road to the field, then the rows, as one path."""

    def __init__(self, frame: UtmFrame, start: Pose) -> None:
        field_ring, layout = self._field(frame, start)
        self.field = Polygon(field_ring) if field_ring else None
        self.layout = layout
        rows_path, rows_speeds = drive_path(field_drive(layout), layout.start_pose, 1.0)
        self.rows_path: list[XY] = rows_path
        self.rows_speeds: list[float | None] = rows_speeds

    @staticmethod
    def _field(frame: UtmFrame, start: Pose) -> tuple[list[XY] | None, FieldLayout]:
        yard = frame.to_xy(demo_farm.YARD_LAT, demo_farm.YARD_LON)
        if math.dist(yard, (start.x, start.y)) < NEAR_DEMO_FARM_M:
            # The demo farm's first field, rows east-west inside a 12 m headland.
            field = demo_farm.FIELDS[0]
            ring = [frame.to_xy(*demo_farm.latlon(e, n)) for e, n in field.corners_m]
            xs, ys = [p[0] for p in ring], [p[1] for p in ring]
            inset = field.headland_m
            west, east = min(xs) + inset, max(xs) - inset
            south, north = min(ys) + inset, max(ys) - inset
            layout = FieldLayout.from_corners(
                (west, south), (east, south), (east, north), ROW_SPACING_M
            )
            return ring, layout
        # Anywhere else: six 100 m rows starting 10 m ahead, advancing to the right.
        ahead = (start.x + 10 * math.cos(start.theta), start.y + 10 * math.sin(start.theta))
        layout = FieldLayout(ahead[0], ahead[1], start.theta, 100.0, 6, ROW_SPACING_M)
        return None, layout

    def lap(self, from_xy: XY) -> PurePursuit:
        """From where the tractor is, by road to the first row, then every row."""
        path = [from_xy, *self.rows_path]
        speeds: list[float | None] = [ROAD_SPEED_MPS, *self.rows_speeds]
        return PurePursuit(
            path, max_speed_mps=3.0, speeds=speeds, lookahead_m=4.0, arrival_tolerance_m=1.0
        )

    def working(self, pose: Pose, on_rows: bool) -> bool:
        """The driver lowers the implement on a row (lined up with the rows, between
        their ends) and lifts it on the road and in the headland turns."""
        layout = self.layout
        dx, dy = pose.x - layout.origin_x, pose.y - layout.origin_y
        along = dx * math.cos(layout.row_heading_rad) + dy * math.sin(layout.row_heading_rad)
        skew = abs(wrap_angle(pose.theta - layout.row_heading_rad))
        lined_up = min(skew, math.pi - skew) < ROW_ALIGNED_RAD
        return on_rows and lined_up and 0.0 <= along <= layout.row_length_m

    def in_field(self, x: float, y: float, on_rows: bool) -> bool:
        if self.field is not None:
            return bool(self.field.contains(Point(x, y)))
        return on_rows


class TractorBehaviour(StateMachine):
    kind = "tractor"
    TRANSITIONS = {IDLE: frozenset({DRIVING}), DRIVING: frozenset({IDLE})}

    def __init__(
        self,
        name: str,
        hardware: Any,
        frame: UtmFrame,
        m2m: M2MSocket,
        now: Callable[[], float],
        scripted: bool = True,
    ) -> None:
        super().__init__(name, IDLE, now)
        self.hw = hardware
        self.frame = frame
        self.streamer = PoseStreamer(m2m)
        self.scripted = scripted
        self.stop_flag = False
        self.fix: Fix = NO_FIX
        self.drive: TractorDrive | None = None
        self.pursuit: PurePursuit | None = None
        self.laps = 0

    def on_answer(self, answer: dict[str, Any]) -> None:
        # A manned tractor takes no tasks; the simulated driver does obey "Stop all".
        self.stop_flag = bool(answer.get("stop"))

    def on_message(self, message: Message) -> None:
        self.streamer.handle(message, self._now())

    def tick(self, dt_s: float, link_age_s: float) -> None:
        self.fix = self.hw.pose.fix()
        pose = self._pose()
        if self.scripted:
            self._drive_script(pose)
        else:
            moving = (self.fix.speed_mps or 0.0) >= MOVING_MPS
            self.go(DRIVING if moving else IDLE, "measured speed")
        self._stream(pose, dt_s)

    def _pose(self) -> Pose | None:
        fix = self.fix
        if not fix.usable_for_control:
            return None
        assert fix.lat is not None and fix.lon is not None and fix.heading_deg is not None
        x, y = self.frame.to_xy(fix.lat, fix.lon)
        # The receiver's heading is a true one; the driver's script steers in the grid.
        return Pose(x, y, self.frame.theta_from_true(fix.heading_deg, fix.lat, fix.lon))

    def _drive_script(self, pose: Pose | None) -> None:
        if self.stop_flag or pose is None:
            self.hw.drive.command(0.0, 0.0)
            self.go(IDLE, "stop from the farmer" if self.stop_flag else "no fix")
            return
        if self.drive is None:
            self.drive = TractorDrive(self.frame, pose)
        if self.pursuit is not None and self.pursuit.done:
            self.laps += 1  # the field is done: back to the first row and again
            self.pursuit = None
        if self.pursuit is None:
            self.pursuit = self.drive.lap((pose.x, pose.y))
        self.go(DRIVING, "the driver sets off")
        u, r = self.pursuit.command(pose)
        self.hw.drive.command(u, r)

    def _stream(self, pose: Pose | None, dt_s: float) -> None:
        fix = self.fix
        if pose is None or fix.lat is None or fix.lon is None:
            return  # never stream a pose a follower must not steer by
        on_rows = self.pursuit is not None and self.pursuit.progress > 0.02
        in_field = self.drive.in_field(pose.x, pose.y, on_rows) if self.drive else True
        yaw_rate = float(getattr(self.hw.drive, "yaw_rate_rps", 0.0)) if self.hw.drive else 0.0
        self.streamer.tick(
            self._now(),
            {
                "lat": round(fix.lat, 8),
                "lon": round(fix.lon, 8),
                "heading": round((fix.heading_deg or 0.0) % 360.0, 2),
                "speed": round(fix.speed_mps or 0.0, 3),
                "yaw_rate": round(yaw_rate, 4),
                "in_field": bool(in_field),
            },
            step_s=dt_s,
        )

    @property
    def moving(self) -> bool:
        return self.state == DRIVING

    def sample(self) -> dict[str, Any]:
        battery = self.hw.battery.level_pct() if self.hw.battery is not None else None
        extras: dict[str, Any] = {
            "fix": self.fix.quality,
            "followers": len(self.streamer.subscribers),
        }
        if self.pursuit is not None:
            extras["progress"] = round(self.pursuit.progress, 4)
        if self.stop_flag:
            extras["stopped"] = True
        pose = self._pose()
        if self.scripted and self.drive is not None and pose is not None:
            on_rows = self.pursuit is not None and self.pursuit.progress > 0.02
            extras["working"] = self.state == DRIVING and self.drive.working(pose, on_rows)
        return {
            **fix_fields(self.fix),
            "battery": None if battery is None else round(battery, 2),
            "state": self.state,
            "extras": extras,
        }
