import math

import pytest

from agents.control.follower import PaperFollower, make_follower
from agents.control.kinematics import Limits, Pose
from agents.control.reference import LeaderState

from .helpers import after, run_follower


@pytest.mark.parametrize(("v_mps", "mode"), [(6 / 3.6, "right"), (1.0, "right"), (1.2, "back")])
def test_on_a_straight_it_settles_v_over_k_pu_behind_its_point(v_mps: float, mode: str) -> None:
    follower = PaperFollower(Limits(max_speed_mps=1.8))
    run = run_follower(follower, lambda t: (v_mps, 0.0), lambda t: mode, seconds=60.0)
    lag_m = after(run, 40.0, run.slot_error_m)
    expected_m = v_mps / 0.3  # 5.56 m at 6 km/h
    assert sum(lag_m) / len(lag_m) == pytest.approx(expected_m, rel=0.05)


def test_it_is_the_paper_controller_by_name() -> None:
    assert isinstance(make_follower("paper", Limits()), PaperFollower)
    with pytest.raises(ValueError, match="unknown follower"):
        make_follower("mpc", Limits())


def test_its_speed_is_limited_and_never_negative() -> None:
    follower = PaperFollower(Limits(max_speed_mps=1.8))
    far_ahead = LeaderState(100.0, 0.0, 0.0)
    u, _ = follower.command(Pose(0.0, 0.0, 0.0), far_ahead, "back", 7.0, 0.1)
    assert u == 1.8
    assert follower.saturated
    u, _ = follower.command(Pose(0.0, 0.0, math.pi), far_ahead, "back", 7.0, 0.1)
    assert 0.0 <= u <= 1.8


def test_the_bearing_is_wrapped_so_crossing_behind_gives_no_derivative_kick() -> None:
    follower = PaperFollower(Limits())
    robot = Pose(0.0, 0.0, 0.0)
    # T_ref just left and just right of straight behind: α jumps from +179° to −179°.
    follower.command(robot, LeaderState(-10.0 + 7.0, 0.1, 0.0), "back", 7.0, 0.1)
    follower.command(robot, LeaderState(-10.0 + 7.0, -0.1, 0.0), "back", 7.0, 0.1)
    assert abs(follower._alpha_rate) < 1.0  # 2π/0.1 s would be 63 rad/s


def test_its_integral_stays_clamped_however_long_the_error_lasts() -> None:
    follower = PaperFollower(Limits())
    robot = Pose(0.0, 0.0, 0.0)
    for _ in range(1000):  # T_ref stays off to the left for 100 s
        _, r = follower.command(robot, LeaderState(0.0, 17.0, 0.0), "right", 7.0, 0.1)
        assert abs(r) <= 0.6
    assert abs(follower.gains.k_ir * follower._integral) <= 0.6 + 1e-9
