"""Sinusoidal reference: derivatives and joint limits."""

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.trajectory import ReferenceBatch, SinusoidTrajectory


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


# --- the reference family and per-run batches ------------------------------------------

FAMILY = SinusoidTrajectory(variation="per-run")


def test_fixed_batch_equals_the_single_trajectory_bit_for_bit():
    t = np.arange(3000) * 1e-3
    one = FAMILY.evaluate(t)
    batch = ReferenceBatch.fixed(FAMILY, 3).evaluate(t)
    for a, b in zip(one, batch):
        assert b.shape == (3, 3000, 6)
        for r in range(3):
            np.testing.assert_array_equal(b[r], a)


def test_batch_evaluate_shapes_and_derivatives():
    refs = FAMILY.draw(7, 4)
    assert refs.evaluate(0.5).q.shape == (4, 6)
    t = np.linspace(0.0, 3.0, 30001)
    ref = refs.evaluate(t)
    h = t[1] - t[0]
    # as for the single reference: O(h^2 w^3 A), with w and A up to 1.25 times larger
    np.testing.assert_allclose(np.gradient(ref.q, h, axis=1)[:, 1:-1], ref.qd[:, 1:-1],
                               atol=2e-6)
    np.testing.assert_allclose(np.gradient(ref.qd, h, axis=1)[:, 1:-1], ref.qdd[:, 1:-1],
                               atol=2e-5)
    # run r follows q = offset + a A sin(2 pi s f t + phi) with its own a, s, phi
    r, j = 2, 4
    expect = (np.deg2rad(FAMILY.offset_deg[j]) + np.deg2rad(FAMILY.amplitude_deg[j])
              * refs.amplitude_scale[r, j] * np.sin(2 * np.pi * FAMILY.frequency_hz[j]
                                                    * refs.frequency_scale[r, j] * t
                                                    + refs.phase[r, j]))
    np.testing.assert_allclose(ref.q[r, :, j], expect, rtol=0, atol=1e-12)


def test_draws_depend_on_seed_and_run_index_only():
    whole = FAMILY.draw(11, 10)
    part = FAMILY.draw(11, [7, 3])
    again = FAMILY.draw(11, 10)
    for f in ("amplitude_scale", "frequency_scale", "phase"):
        np.testing.assert_array_equal(getattr(part, f), getattr(whole, f)[[7, 3]])
        np.testing.assert_array_equal(getattr(again, f), getattr(whole, f))
        np.testing.assert_array_equal(getattr(whole.subset([7, 3]), f), getattr(part, f))
    other = FAMILY.draw(12, 10)
    assert not np.array_equal(other.phase, whole.phase)
    both = ReferenceBatch.concatenate([whole.subset(slice(0, 4)), whole.subset(slice(4, 10))])
    np.testing.assert_array_equal(both.amplitude_scale, whole.amplitude_scale)


def test_draws_fill_the_family_and_stay_in_bounds():
    refs = FAMILY.draw(0, 2000)
    for arr, (lo, hi) in ((refs.amplitude_scale, FAMILY.amplitude_scale),
                          (refs.frequency_scale, FAMILY.frequency_scale)):
        assert arr.min() >= lo and arr.max() < hi
        # 2000 x 6 uniform draws: the extremes come within 1 % of the bounds
        assert arr.min() < lo + 0.01 * (hi - lo) and arr.max() > hi - 0.01 * (hi - lo)
    assert refs.phase.min() >= 0.0 and refs.phase.max() < 2 * np.pi
    # without random phase: the base phase, the factors unchanged
    fixed_phase = SinusoidTrajectory(variation="per-run", random_phase=False,
                                     phase_deg=(10, 20, 30, 40, 50, 60)).draw(0, 5)
    np.testing.assert_array_equal(fixed_phase.phase,
                                  np.tile(np.deg2rad([10, 20, 30, 40, 50, 60.0]), (5, 1)))
    np.testing.assert_array_equal(fixed_phase.amplitude_scale, refs.amplitude_scale[:5])
    # zero-width intervals give exactly the bound
    one = SinusoidTrajectory(amplitude_scale=(1.1, 1.1), frequency_scale=(0.9, 0.9)).draw(3, 4)
    assert np.all(one.amplitude_scale == 1.1) and np.all(one.frequency_scale == 0.9)


def test_every_drawn_reference_inside_the_puma_limits():
    from robofdc.robots import puma560
    robot = puma560()
    FAMILY.check_limits(robot.q_min, robot.q_max, family=True)
    refs = FAMILY.draw(5, 500)
    # 12 s covers more than a period of the slowest member (0.15 Hz)
    q = refs.evaluate(np.arange(0.0, 12.0, 0.01)).q
    assert np.all(q >= robot.q_min) and np.all(q <= robot.q_max)
    # the extreme members: offset +- 1.25 A is inside too
    amp = np.deg2rad(FAMILY.amplitude_deg) * FAMILY.amplitude_scale[1]
    off = np.deg2rad(FAMILY.offset_deg)
    assert np.all(off - amp >= robot.q_min) and np.all(off + amp <= robot.q_max)


def test_family_leaving_the_limits_is_refused_only_where_it_is_used():
    from robofdc.robots import puma560
    robot = puma560()
    wide = SinusoidTrajectory(amplitude_scale=(0.75, 3.0))   # joint 3: -180 +- 60 deg
    wide.check_limits(robot.q_min, robot.q_max)              # the base reference fits
    with pytest.raises(ConfigError, match=r"trajectory\.amplitude_scale: expected .*joint 3"):
        wide.check_limits(robot.q_min, robot.q_max, family=True)


@pytest.mark.parametrize("key, value, fragment", [
    ("amplitude_scale", (-0.1, 1.0), "amplitude_scale"),
    ("amplitude_scale", (1.25, 0.75), "min <= max"),
    ("frequency_scale", (0.75, float("nan")), "finite"),
    ("frequency_scale", (0.5,), "[min, max]"),
    ("frequency_scale", (1.0, 200.0), "50 Hz"),
    ("variation", "sometimes", "variation"),
    ("random_phase", 1, "random_phase"),
])
def test_bad_family_is_refused(key, value, fragment):
    with pytest.raises(ConfigError, match=key) as info:
        SinusoidTrajectory(**{key: value})
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_batch_checks_its_arrays():
    ones = np.ones((2, 6))
    with pytest.raises(ConfigError, match="frequency_scale"):
        ReferenceBatch(FAMILY, ones, np.ones((3, 6)), ones)
    with pytest.raises(ConfigError, match="amplitude_scale"):
        ReferenceBatch(FAMILY, -ones, ones, ones)
    b = ReferenceBatch(FAMILY, ones, ones, ones)
    with pytest.raises(ValueError):
        b.phase[0, 0] = 1.0  # read-only
