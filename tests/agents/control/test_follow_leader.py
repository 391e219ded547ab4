"""The Follow leader task's driving: prediction, gaps, halt, side kept, rejoin, keeping clear."""

import math

import pytest

from agents.control.clearance import ClearanceGuard
from agents.control.drive_script import FieldLayout, ScriptedDriver, field_drive
from agents.control.follow_leader import (
    CAREFUL_AT_TIMEOUT,
    FollowLeader,
    LeaderFix,
    ProtectiveStop,
    careful_speed_mps,
    predict,
)
from agents.control.kinematics import DiffDrive, Limits, Pose
from agents.control.reference import LeaderState, reference_pose, to_body

DT = 0.05
LIMITS = Limits(max_speed_mps=2.5)


def test_a_pose_is_carried_forward_along_the_leaders_own_arc():
    v, omega, age = 2.0, 0.3, 0.8
    ahead = predict(LeaderState(0.0, 0.0, 0.0, v, omega), age)
    radius = v / omega
    assert ahead.x == pytest.approx(radius * math.sin(omega * age), abs=1e-9)
    assert ahead.y == pytest.approx(radius * (1 - math.cos(omega * age)), abs=1e-9)
    assert ahead.theta == pytest.approx(omega * age) and (ahead.v, ahead.omega) == (v, omega)
    assert predict(LeaderState(1.0, 2.0, 0.5, 1.0, 0.0), 0.0) == LeaderState(
        1.0, 2.0, 0.5, 1.0, 0.0
    )


def test_a_pose_in_a_headland_turn_is_carried_on_only_until_the_tractor_has_turned_round():
    ahead = predict(LeaderState(0.0, 0.0, 0.0, 2.0, 0.5), 4.0, turn_left=math.pi / 2)
    assert ahead.theta == pytest.approx(math.pi / 2) and ahead.omega == 0.0
    straight_on = 2.0 * (4.0 - math.pi)  # metres driven north after the quarter-turn
    assert ahead.y == pytest.approx(4.0 + straight_on, abs=1e-9)


def test_a_pose_from_the_straight_between_a_u_turns_halves_keeps_the_turns_yaw_rate():
    """Carried on straight through an outage there, the robot once drove on 45 degrees
    off the tractor's heading while the tractor turned on (the worst realistic seeds)."""
    follow, robot = FollowLeader("default", LIMITS), Pose(7.0, 0.0, math.pi / 2)
    tractor, t = LeaderState(0.0, 0.0, math.pi / 2, 2.0, 0.0), 0.0

    def drive(seconds: float, omega: float) -> None:
        nonlocal tractor, t
        for _ in range(round(seconds / DT)):
            turning = LeaderState(tractor.x, tractor.y, tractor.theta, 2.0, omega)
            tractor = predict(turning, DT)
            follow.command(t, robot, LeaderFix(tractor, 0.0), "right", 7.0)
            t += DT

    drive(5.0, 0.0)  # up the row
    drive(3.0, -0.4)  # the first quarter of the turn, and more
    drive(0.5, 0.0)  # the short straight in the middle
    follow.command(t + 2.0, robot, LeaderFix(tractor, 2.0), "right", 7.0)
    assert follow.leader_now is not None
    turned_on = tractor.theta - follow.leader_now.theta
    assert turned_on == pytest.approx(0.4 * 2.0, abs=0.05)


def test_a_gap_is_bridged_more_carefully_as_it_grows():
    speeds = [careful_speed_mps(age, 2.5, 1.0) for age in (0.0, 0.3, 0.5, 0.8, 1.0)]
    assert speeds[:2] == [2.5, 2.5]
    assert speeds[1] > speeds[2] > speeds[3] > speeds[4] == pytest.approx(2.5 * CAREFUL_AT_TIMEOUT)


class Field:
    """A scripted tractor (rows 14 m apart, U-turns) and a robot with FollowLeader on it."""

    def __init__(self, controller: str = "default", rows: int = 3) -> None:
        layout = FieldLayout(0.0, 0.0, math.pi / 2, 60.0, rows, 14.0, advance="right")
        self.driver = ScriptedDriver(field_drive(layout), layout.start_pose)
        start = reference_pose(LeaderState(0.0, 0.0, math.pi / 2), "right", 7.0)
        self.robot = DiffDrive(Pose(start.x, start.y, start.theta), LIMITS)
        self.follow = FollowLeader(controller, LIMITS)
        self.t = 0.0
        self.last: LeaderFix | None = None
        self.separation: list[float] = []
        self.left_of_tractor: list[float] = []  # the robot's left offset in the tractor's frame
        self.rows: list[int] = []

    def step(self, link_up: bool = True) -> tuple[float, float]:
        state = self.driver.state
        if link_up:
            self.last = LeaderFix(state, 0.0)
        elif self.last is not None:
            self.last = LeaderFix(self.last.state, self.last.age_s + DT)
        u, r = self.follow.command(self.t, self.robot.pose, self.last, "right", 7.0)
        pose = self.robot.pose
        self.separation.append(math.hypot(pose.x - state.x, pose.y - state.y))
        self.left_of_tractor.append(to_body(state.x, state.y, state.theta, pose.x, pose.y)[1])
        seg = self.driver.segment
        self.rows.append(seg.row_index if seg.kind == "row" else -1)
        self.driver.step(DT)
        self.robot.step(u, r, DT)
        self.t += DT
        return u, r

    def run(self, seconds: float, link_up: bool = True) -> None:
        for _ in range(round(seconds / DT)):
            self.step(link_up)

    def run_until_row(self, row: int, then_s: float) -> None:
        while not (self.driver.segment.kind == "row" and self.driver.segment.row_index == row):
            self.step()
        self.run(then_s)


def test_a_follower_halts_after_the_link_timeout_and_resumes_on_its_side():
    field = Field()
    field.run(20.0)
    moving = []
    for _ in range(round(3.0 / DT)):
        u, _ = field.step(link_up=False)
        moving.append((field.last.age_s, u))
    before_timeout = [u for age, u in moving if age <= 0.9]
    after = [u for age, u in moving if age > 1.0]
    assert min(before_timeout) > 0.5  # the prediction bridges the gap
    assert after and set(after) == {0.0} and field.follow.halted
    field.step()
    assert field.follow.rejoining and field.follow.follower.catching_up
    field.run(12.0)
    assert not field.follow.follower.catching_up
    assert not field.follow.waiting_for_leader and not field.follow.rejoining
    assert field.follow.follower.slot_error_m < 0.2
    assert max(field.left_of_tractor) < -6.0  # right of the tractor all along: never across
    assert min(field.separation) > 6.0


def test_the_field_side_is_kept_through_a_halt_after_a_u_turn():
    field = Field()
    field.run_until_row(1, 15.0)  # up row 0 on the tractor's right, back down row 1
    assert field.follow.follower.effective_mode == "left"  # the unworked side, going back
    field.run(3.0, link_up=False)
    assert field.follow.halted
    field.run(15.0)
    assert field.follow.follower.effective_mode == "left"
    rows = zip(field.left_of_tractor, field.rows, strict=True)
    in_row_1 = [left for left, row in rows if row == 1]
    assert min(in_row_1[-100:]) > 6.5  # on the tractor's left, its slot, 7 m off
    assert min(field.separation) > 5.0


def test_a_link_lost_in_the_middle_of_a_turn_never_leaves_the_robot_in_the_tractors_way():
    for outage_at_s in (1.0, 2.5, 4.0, 5.5, 7.0):
        field = Field()
        while field.driver.segment.kind != "turn":
            field.step()
        field.run(outage_at_s)
        field.run(3.0, link_up=False)
        field.run(25.0)
        assert min(field.separation) > 3.0, outage_at_s
        assert field.follow.follower.slot_error_m < 0.3, outage_at_s


def test_halting_in_the_tractors_path_is_not_safe_and_beside_it_is():
    guard = ClearanceGuard(LIMITS)
    tractor = LeaderState(0.0, 0.0, 0.0, 2.0, 0.0)
    ahead_of_it = Pose(8.0, 0.5, 0.0)
    beside_it = Pose(0.0, -7.0, 0.0)
    assert not guard.halt_is_safe(ahead_of_it, 1.5, tractor, None)
    assert guard.halt_is_safe(beside_it, 1.5, tractor, None)


def test_halting_behind_a_tractor_that_stands_or_drives_away_is_safe_however_near():
    guard = ClearanceGuard(LIMITS)
    behind_it = Pose(-4.8, 0.0, 0.0)  # in its tracks, nearer than the 5 m halt clearance
    standing = LeaderState(0.0, 0.0, 0.0, 0.0, 0.0)
    driving_away = LeaderState(0.0, 0.0, 0.0, 1.0, 0.0)
    assert guard.halt_is_safe(behind_it, 0.0, standing, None)
    assert guard.halt_is_safe(behind_it, 0.0, driving_away, None)
    assert not guard.halt_is_safe(Pose(4.8, 0.0, 0.0), 0.0, driving_away, None)  # ahead


def test_a_follower_that_would_halt_in_the_tractors_way_drives_on_out_of_it_first():
    follow = FollowLeader("default", LIMITS)
    robot = DiffDrive(Pose(-5.0, 0.0, 0.0), LIMITS)  # follow-me, 5 m behind a tractor
    tractor = Pose(0.0, 0.0, 0.0)
    t = 0.0
    for _ in range(200):  # the tractor drives east; the robot settles behind it
        fix = LeaderFix(LeaderState(tractor.x, tractor.y, 0.0, 1.5, 0.0), 0.0)
        u, r = follow.command(t, robot.pose, fix, "back", 5.0)
        tractor = Pose(tractor.x + 1.5 * DT, 0.0, 0.0)
        robot.step(u, r, DT)
        t += DT
    # The tractor turns round and comes back along its track, towards the robot.
    turned = LeaderState(tractor.x, tractor.y, math.pi, 1.5, 0.0)
    follow.command(t, robot.pose, LeaderFix(turned, 0.0), "back", 5.0)
    stale = LeaderFix(turned, 1.2)  # and then the link goes
    u, _ = follow.command(t + 1.2, robot.pose, stale, "back", 5.0)
    assert follow.waiting_for_leader and not follow.halted
    assert follow.clearing_way and u != 0.0


def test_while_rejoining_a_command_into_the_tractor_gives_way_to_a_safe_one():
    guard = ClearanceGuard(LIMITS)
    tractor = LeaderState(0.0, 0.0, 0.0, 2.0, 0.0)  # heading east at 2 m/s
    robot = Pose(12.0, 0.0, math.pi)  # ahead of it, facing it
    chosen = guard.choose(robot, 0.0, (2.0, 0.0), tractor, None, 20.0)
    assert chosen[0] < 0.0  # it backs away; it neither drives at it nor waits for it
    beside = Pose(0.0, -7.0, 0.0)
    assert guard.choose(beside, 1.5, (2.0, 0.05), tractor, None, 3.0) == (2.0, 0.05)


def test_rejoining_never_cuts_into_the_tractors_strip_ahead_of_it():
    guard = ClearanceGuard(LIMITS)
    crawling = LeaderState(0.0, 0.0, 0.0, 0.3, 0.0)  # far from reaching the robot
    right_of_its_path = Pose(15.0, -6.0, math.pi / 2)
    across = (2.0, 0.0)  # north, across the strip the tractor is about to drive
    assert guard.choose(right_of_its_path, 2.0, across, crawling, None, 10.0) != across
    along = (2.0, 0.0)
    beside = Pose(15.0, -6.0, 0.0)
    assert guard.choose(beside, 2.0, along, crawling, None, 10.0) == along


def test_rejoining_behind_the_tractor_in_its_tracks_closes_up_to_the_slot():
    """Follow-me (back, 5 m): the slot is in the tractor's tracks. Judged at the same
    instants, driving there is not "in its strip ahead", and a robot that makes up its
    slot error and then keeps the tractor's pace stays clear of it."""
    guard = ClearanceGuard(LIMITS)
    tractor = LeaderState(0.0, 0.0, 0.0, 1.0, 0.0)  # heading east at 1 m/s
    behind = Pose(-6.0, 0.0, 0.0)  # 1 m short of its slot 5 m behind
    catching_up = (1.8, 0.0)
    assert guard.choose(behind, 1.0, catching_up, tractor, None, 1.0) == catching_up
    closing_fast = Pose(-4.5, 0.0, 0.0)  # already at 1.8 m/s, 4.5 m behind it
    assert guard.choose(closing_fast, 1.8, catching_up, tractor, None, 9.0) != catching_up


def test_within_3_m_of_the_tractor_the_robot_may_only_move_away():
    stop = ProtectiveStop()
    robot = Pose(2.0, 0.0, 0.0)  # 2 m east of the tractor, facing east
    assert stop.limit(robot, 0.0, 0.0, 1.0) == 1.0 and stop.too_close
    assert stop.limit(robot, 0.0, 0.0, -1.0) == 0.0
    assert stop.limit(Pose(3.5, 0.0, math.pi), 0.0, 0.0, 1.0) == 0.0  # clears only past 4 m
    assert stop.limit(Pose(4.5, 0.0, math.pi), 0.0, 0.0, 1.0) == 1.0 and not stop.too_close
