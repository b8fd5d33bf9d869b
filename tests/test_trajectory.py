"""Sinusoidal reference: derivatives and joint limits."""

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.trajectory import SinusoidTrajectory


def test_derivatives_match_finite_differences():
    traj = SinusoidTrajectory()
    t = np.linspace(0.0, 3.0, 30001)
    ref = traj.evaluate(t)
    h = t[1] - t[0]
    # Central differences of a smooth sinusoid: error O(h^2 w^3 A) ~ 1e-7 here.
    np.testing.assert_allclose(np.gradient(ref.q, h, axis=0)[1:-1], ref.qd[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(ref.qd, h, axis=0)[1:-1], ref.qdd[1:-1], atol=1e-5)
    assert ref.q.shape == (30001, 6)


def test_default_inside_puma_limits():
    from robofdc.robots import puma560
    robot = puma560()
    SinusoidTrajectory().check_limits(robot.q_min, robot.q_max)
    with pytest.raises(ConfigError, match="joint 2"):
        SinusoidTrajectory(offset_deg=(0, 230, -90, 0, 0, 0)).check_limits(robot.q_min, robot.q_max)
