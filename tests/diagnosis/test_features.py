"""Residual-energy features (paper Eq. 23): vectorised transformer vs a direct loop."""

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.features import FEATURE_NAMES, ResidualEnergy, energy_at, residual_channels


def _loop_energy(r, window, hop):
    rows = []
    for i in range(r.shape[0]):
        for s in range(0, r.shape[1] - window + 1, hop):
            rows.append([sum(float(r[i, k, c]) ** 2 for k in range(s, s + window))
                         for c in range(r.shape[2])])
    return np.asarray(rows)


@pytest.mark.parametrize("window,hop", [(1, 1), (7, 3), (50, 1), (64, 64)])
def test_transform_equals_direct_loop(window, hop):
    rng = np.random.default_rng(1)
    # Mixed scales as in practice: 1e-5 rad position, 1e-1 N*m torque residuals.
    r = np.concatenate([1e-5 * rng.normal(size=(3, 200, 6)),
                        1e-1 * rng.normal(size=(3, 200, 6))], axis=-1)
    got = ResidualEnergy(window, hop).fit(r).transform(r)
    want = _loop_energy(r, window, hop)
    # Cumulative sums in float64: the error is ~1e-16 of the run's total energy.
    scale = np.square(r).sum(axis=1).max(axis=0)
    assert got.shape == want.shape
    assert np.all(np.abs(got - want) <= 1e-12 * scale)
    assert np.all(got >= 0)


def test_energy_at_selected_windows_and_feature_layout():
    rng = np.random.default_rng(2)
    pos, tau = rng.normal(size=(2, 2, 30, 6))
    ch = residual_channels(pos, tau)
    assert ch.shape == (2, 30, 12) and len(FEATURE_NAMES) == 12
    run, start = np.array([1, 0, 1]), np.array([0, 5, 20])
    e = energy_at(ch, run, start, 10)
    for i in range(3):
        np.testing.assert_allclose(e[i, :6], (pos[run[i], start[i]:start[i] + 10] ** 2).sum(0))
        np.testing.assert_allclose(e[i, 6:], (tau[run[i], start[i]:start[i] + 10] ** 2).sum(0))


def test_window_longer_than_run_is_refused():
    r = np.zeros((1, 10, 12))
    with pytest.raises(ConfigError, match="window"):
        ResidualEnergy(11, 1).fit(r)
    with pytest.raises(ConfigError, match="window"):
        energy_at(r, np.array([0]), np.array([5]), 6)
    with pytest.raises(ConfigError, match="hop"):
        ResidualEnergy(5, 0).fit(r)
