"""robofdc.detection on synthetic residuals whose answers are known by construction."""

import numpy as np
import pytest

from robofdc.detection import (ROC_EDGES, calibrate, magnitude_error, roc_from_histograms,
                               run_metrics, statistic, window_energies, window_labels)
from robofdc.errors import ConfigError

DT = 1e-3
N_STEPS = 1000
WINDOW, HOP = 50, 10


def _residuals(n_runs, seed, step_joint=None, onset=600, height=0.0):
    rng = np.random.default_rng(seed)
    pos = rng.normal(scale=1e-5, size=(n_runs, N_STEPS, 6))
    tau = rng.normal(scale=0.01, size=(n_runs, N_STEPS, 6))
    if step_joint is not None:
        tau[:, onset:, step_joint - 1] += height
    return pos, tau


def test_labels_normal_faulty_ambiguous():
    lab = window_labels(np.array([0, 10, 20, 30]), 15, np.array([25, 25]), np.array([True, False]))
    np.testing.assert_array_equal(lab, [[0, 0, -1, 1], [0, 0, 0, 0]])


def test_step_fault_detected_with_the_expected_delay_and_isolated():
    cal = calibrate(window_energies(*_residuals(8, 0), WINDOW, HOP).energy, 0.999)
    # a 1 N*m step is 100 noise std: the first window containing one faulty tick alarms
    w = window_energies(*_residuals(3, 1, step_joint=4, onset=605, height=1.0), WINDOW, HOP)
    m = run_metrics(w, cal, np.full(3, 605), np.ones(3, bool), DT, settle=0)
    assert m.detected.all()
    # first window with last tick >= 605 starts at 560 (ends 609): delay 4 ticks
    np.testing.assert_allclose(m.delay_s, 4 * DT)
    np.testing.assert_array_equal(m.isolated_joint, 4)
    assert m.hist_fault.sum() == 3 * np.sum(w.start >= 605)


def test_false_alarms_are_rare_on_fault_free_runs_and_fraction_defined():
    cal = calibrate(window_energies(*_residuals(16, 2), WINDOW, HOP).energy, 0.99)
    w = window_energies(*_residuals(16, 3), WINDOW, HOP)
    m = run_metrics(w, cal, np.zeros(16, int), np.zeros(16, bool), DT, settle=0)
    assert not m.detected.any() and np.isnan(m.delay_s).all()
    assert np.all(m.normal_windows == w.start.size) and np.all(m.fault_windows == 0)
    # 16 calibration runs at the 0.99 quantile: a few percent of fresh windows at most
    assert 0.0 <= np.mean(m.false_alarm_fraction) < 0.05
    d = statistic(w.energy, cal.reference)
    np.testing.assert_allclose(m.false_alarm_fraction, np.mean(d > cal.threshold, axis=1))


def test_roc_separable_gives_auc_one_and_matches_sklearn_on_raw_scores():
    from sklearn.metrics import roc_auc_score
    rng = np.random.default_rng(4)
    normal = 10 ** rng.uniform(-2, -0.5, size=500)
    fault = 10 ** rng.uniform(0.5, 2, size=300)

    def bins(d):
        return np.bincount(np.searchsorted(ROC_EDGES, np.log10(d), side="right"),
                           minlength=ROC_EDGES.size + 1)
    _, _, _, auc = roc_from_histograms(bins(normal), bins(fault))
    assert auc == pytest.approx(1.0)
    # overlapping scores: binned AUC within the bin width of sklearn's exact AUC
    normal = 10 ** rng.normal(0, 0.5, size=2000)
    fault = 10 ** rng.normal(0.4, 0.5, size=2000)
    _, _, _, auc = roc_from_histograms(bins(normal), bins(fault))
    exact = roc_auc_score(np.r_[np.zeros(2000), np.ones(2000)], np.log10(np.r_[normal, fault]))
    assert auc == pytest.approx(exact, abs=0.02)


def test_magnitude_error_of_an_exact_estimate_is_zero():
    f = np.zeros((2, N_STEPS, 6))
    f[:, :, 1] = 0.05                       # constant bias
    f[:, 500:, 1] += 0.2                    # estimate follows the 0.2 N*m fault
    err, corr = magnitude_error(f, np.array([2, 0]), np.array([0.2, 0.0]),
                                np.array([500, 500]), first=100, settle=50)
    assert err[0] == pytest.approx(0.05) and corr[0] == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(err[1]) and np.isnan(corr[1])


def test_calibration_refuses_empty_and_bad_quantile():
    with pytest.raises(ConfigError, match="energy"):
        calibrate(np.zeros((0, 3, 12)), 0.9)
    with pytest.raises(ConfigError, match="n_runs >= 2"):
        calibrate(np.ones((1, 3, 12)), 0.9)
    with pytest.raises(ConfigError, match="detector_quantile"):
        calibrate(np.ones((1, 3, 12)), 1.5)
