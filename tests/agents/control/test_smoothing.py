import math
import statistics

import numpy as np

from agents.control.kinematics import Limits, Pose
from agents.control.reference import LeaderState
from agents.control.smoothing import LeaderSmoother, RobotSmoother


def test_it_takes_out_most_of_the_noise_of_a_leader_on_a_straight() -> None:
    rng = np.random.default_rng(3)
    smoother = LeaderSmoother()
    raw, smooth = [], []
    for k in range(600):
        y_true = 0.0
        fix = LeaderState(1.5 * k * 0.1, y_true + 0.02 * float(rng.normal()), 0.0, 1.5, 0.0)
        out = smoother.update(fix, 0.1)
        if k > 50:
            raw.append(fix.y)
            smooth.append(out.y)
    assert statistics.pstdev(smooth) < 0.5 * statistics.pstdev(raw)


def test_it_follows_a_turning_leader_without_lagging_behind() -> None:
    smoother = LeaderSmoother()
    v, omega = 2.0, 0.3
    out = None
    for k in range(100):  # a circle of R = 6.7 m, exact fixes
        t = k * 0.1
        theta = omega * t
        x, y = (v / omega) * math.sin(theta), (v / omega) * (1 - math.cos(theta))
        out = smoother.update(LeaderState(x, y, theta, v, omega), 0.1)
    assert out is not None
    assert math.hypot(out.x - x, out.y - y) < 0.01


def test_the_robot_observer_starts_again_after_a_jump() -> None:
    smoother = RobotSmoother(Limits())
    smoother.update(Pose(0.0, 0.0, 0.0))
    far = smoother.update(Pose(10.0, 0.0, 0.0))
    assert (far.x, far.y) == (10.0, 0.0)
