"""Equation (3) against values worked by hand, for each mode."""

import math

import pytest

from agents.control.reference import LeaderState, reference_point, reference_pose

LAMBDA_M = 7.0


@pytest.mark.parametrize(
    ("theta", "mode", "expected"),
    [
        # Heading east: right is south, left is north, back is west.
        (0.0, "right", (100.0, 193.0)),
        (0.0, "left", (100.0, 207.0)),
        (0.0, "back", (93.0, 200.0)),
        # Heading north: right is east.
        (math.pi / 2, "right", (107.0, 200.0)),
        (math.pi / 2, "left", (93.0, 200.0)),
        (math.pi / 2, "back", (100.0, 193.0)),
        # Heading north-east: right is south-east, 7/√2 = 4.9497 each way.
        (math.pi / 4, "right", (104.9497, 195.0503)),
        (math.pi / 4, "left", (95.0503, 204.9497)),
        (math.pi / 4, "back", (95.0503, 195.0503)),
    ],
)
def test_equation_3_puts_the_point_where_the_mode_says(
    theta: float, mode: str, expected: tuple[float, float]
) -> None:
    x, y = reference_point(LeaderState(100.0, 200.0, theta), mode, LAMBDA_M)
    assert x == pytest.approx(expected[0], abs=1e-4)
    assert y == pytest.approx(expected[1], abs=1e-4)


def test_table_2s_beta_of_2_pi_would_put_the_point_ahead_so_right_uses_pi_over_2() -> None:
    leader = LeaderState(0.0, 0.0, 0.0)
    misprint = (LAMBDA_M * math.cos(0.0 - 2 * math.pi), LAMBDA_M * math.sin(0.0 - 2 * math.pi))
    assert misprint == pytest.approx((7.0, 0.0))  # ahead of the tractor
    assert reference_point(leader, "right", LAMBDA_M) == pytest.approx((0.0, -7.0))


def test_the_outside_slot_moves_faster_than_the_tractor_and_the_inside_one_slower() -> None:
    # Turning left at 2 m/s, 0.2 rad/s: right is outside, v + λω; left inside, v − λω.
    leader = LeaderState(0.0, 0.0, 0.0, v=2.0, omega=0.2)
    assert reference_pose(leader, "right", LAMBDA_M).speed_along_mps == pytest.approx(3.4)
    assert reference_pose(leader, "left", LAMBDA_M).speed_along_mps == pytest.approx(0.6)
    back = reference_pose(leader, "back", LAMBDA_M)
    assert (back.vx, back.vy) == pytest.approx((2.0, -1.4))  # swings sideways


def test_an_unknown_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="front"):
        reference_point(LeaderState(0.0, 0.0, 0.0), "front", LAMBDA_M)
