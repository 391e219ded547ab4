import math

import pytest

from agents.control.follower import SlotFollower, field_mode, make_follower, saturate
from agents.control.kinematics import Limits, Pose
from agents.control.reference import LeaderState

from .helpers import after, run_follower


def test_the_default_controller_is_the_slot_tracker() -> None:
    assert isinstance(make_follower("default", Limits()), SlotFollower)


@pytest.mark.parametrize("v_mps", [0.8, 1.67, 3.0])
def test_it_holds_its_slot_on_a_straight_at_any_speed_without_retuning(v_mps: float) -> None:
    limits = Limits(max_speed_mps=3.5)
    run = run_follower(
        SlotFollower(limits), lambda t: (v_mps, 0.0), lambda t: "right", 60.0, limits=limits
    )
    # Starting from rest while the tractor drives off: caught up and then exact.
    assert max(after(run, 20.0, run.slot_error_m)) < 0.01


def test_it_holds_a_left_slot_round_a_gentle_curve() -> None:
    # R = 50 m at 1.67 m/s: the slot moves at v(1 - λ/R), the feed-forward knows.
    run = run_follower(
        SlotFollower(Limits()), lambda t: (1.67, 1.67 / 50.0), lambda t: "left", 60.0
    )
    assert max(after(run, 20.0, run.slot_error_m)) < 0.05


def test_an_outside_headland_turn_needs_no_more_than_the_tractors_speed() -> None:
    # Straight, then a left U-turn of R = 6 m at 1.8 m/s with the slot 7 m to the right:
    # in the tractor's frame it would need 1.8·(1 + 7/6) = 3.9 m/s; the limit is 2.0.
    def motion(t: float) -> tuple[float, float]:
        in_turn = 20.0 <= t < 20.0 + math.pi * 6.0 / 1.8
        return 1.8, (1.8 / 6.0 if in_turn else 0.0)

    limits = Limits(max_speed_mps=2.0)
    follower = SlotFollower(limits)
    run = run_follower(follower, motion, lambda t: "right", 60.0, limits=limits)
    assert max(after(run, 10.0, run.slot_error_m)) < 0.6
    assert max(after(run, 45.0, run.slot_error_m)) < 0.05
    assert min(run.separation_m) > 6.0
    # It stayed on the same side of the field, so it now reads as the tractor's left.
    assert follower.effective_mode == "left"


def test_saturation_keeps_the_curvature() -> None:
    limits = Limits(max_speed_mps=2.0, max_yaw_rate_rps=0.6)
    u, r, saturated = saturate(4.0, 0.4, limits)
    assert saturated
    assert (u, r) == pytest.approx((2.0, 0.2))
    u, r, saturated = saturate(1.0, 1.2, limits)
    assert (u, r) == pytest.approx((0.5, 0.6))
    assert saturate(1.0, 0.1, limits) == (1.0, 0.1, False)


def test_catching_up_the_yaw_limit_clamps_the_turn_alone() -> None:
    limits = Limits(max_speed_mps=2.0, max_yaw_rate_rps=0.6)
    assert saturate(1.0, 1.2, limits, keep_speed=True) == (1.0, 0.6, True)
    u, r, _ = saturate(4.0, -2.0, limits, keep_speed=True)  # the speed limit still applies
    assert (u, r) == pytest.approx((2.0, -0.6))


def test_metres_behind_and_off_heading_a_rejoining_robot_turns_without_braking() -> None:
    """Back from a link loss 5 m behind its slot and 45 degrees off the row: keeping the
    curvature, it would crawl round at a fraction of its speed while the slot drives
    away; catching up, it turns at its yaw limit just as fast and keeps its speed."""
    limits = Limits(max_speed_mps=2.5)
    tractor = LeaderState(0.0, 0.0, math.pi / 2, 1.75, 0.0)  # up the row, due north
    robot = Pose(7.0, -5.0, math.pi / 2 + math.radians(45.0))  # behind its right slot

    def command(catching_up: bool) -> tuple[float, float]:
        follower = SlotFollower(limits)
        follower.catching_up = catching_up
        return follower.command(robot, tractor, "right", 7.0, 0.05)

    (u_curve, r_curve), (u_fast, r_fast) = command(False), command(True)
    assert r_curve == pytest.approx(-0.6) and r_fast == pytest.approx(-0.6)
    assert u_curve < 1.0 and u_fast > 2.0 * u_curve
    near = Pose(7.0, -0.5, math.pi / 2 + math.radians(45.0))  # in its slot: keep the curve
    follower = SlotFollower(limits)
    follower.catching_up = True
    u_near, r_near = follower.command(near, tractor, "right", 7.0, 0.05)
    assert abs(r_near) == pytest.approx(0.6) and u_near < 1.0


def test_follow_me_on_the_road_becomes_parallel_in_the_field_without_a_jump() -> None:
    # The leader enters the field at t = 30 s and leaves it at t = 100 s.
    def in_field(t: float) -> bool:
        return 30.0 <= t < 100.0

    limits = Limits(max_speed_mps=2.0)
    follower = SlotFollower(limits)
    run = run_follower(
        follower,
        lambda t: (1.5, 0.0),
        lambda t: field_mode("right", in_field(t)),
        160.0,
        limits=limits,
    )
    steps = [abs(b - a) for a, b in zip(run.u_cmd, run.u_cmd[1:], strict=False)]
    assert max(after(run, 5.0, steps[:1] + steps)) < 0.1  # m/s per 0.1 s step: no jump
    # Behind on the road, beside in the field, behind again.
    road = [p for t, p in zip(run.t, run.robot, strict=True) if 20.0 <= t < 30.0]
    beside = [p for t, p in zip(run.t, run.robot, strict=True) if 80.0 <= t < 100.0]
    home = [p for t, p in zip(run.t, run.robot, strict=True) if t >= 150.0]
    assert all(abs(p.y) < 0.05 for p in road)
    assert all(abs(p.y + 7.0) < 0.05 for p in beside)
    assert all(abs(p.y) < 0.05 for p in home)
    assert max(after(run, 80.0, run.slot_error_m)[:200]) < 0.05
    assert min(run.separation_m) > 6.5


def test_field_mode_is_back_until_the_leader_is_in_the_field() -> None:
    assert field_mode("right", leader_in_field=False) == "back"
    assert field_mode("right", leader_in_field=True) == "right"
