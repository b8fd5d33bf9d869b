"""SVM pipelines (paper Eq. 24-40) against libsvm's exact SVC, and the baselines."""

import numpy as np
import pytest

from robofdc.classify import (class_accuracy, confusion, make_baseline, make_exact_svm,
                              make_svm)
from robofdc.errors import ConfigError


def _centres(seed, shift=1.0):
    """Log-space centres of four classes of 12 'energies'."""
    return shift * np.random.default_rng(seed).normal(size=(4, 12))


def _draw(centres, n_per_class, seed):
    """Log-normal 'energies' around ``centres`` (0.5 std in log space), labels 0..3.

    Training and test sets are separate draws (different seeds) around the same
    centres, so an accuracy on the test set is one on points the model never saw.
    """
    rng = np.random.default_rng(seed)
    X = np.concatenate([np.exp(c + 0.5 * rng.normal(size=(n_per_class, 12))) for c in centres])
    y = np.repeat(np.arange(len(centres)), n_per_class)
    return X, y


def test_linear_svm_pipeline_small_problem():
    centres = _centres(0)
    X, y = _draw(centres, 300, seed=1)
    Xt, yt = _draw(centres, 300, seed=2)  # held out: same classes, new points
    model = make_svm("linear", seed=0).fit(X, y)
    acc = class_accuracy(yt, model.predict(Xt))
    # measured 0.999 average, 0.997 worst class (0.997-1.0 over other seeds)
    assert acc["average"] > 0.97 and min(acc[c] for c in ("normal", "actuator", "sensor",
                                                          "actuator-sensor")) > 0.95
    assert set(acc) == {"normal", "actuator", "sensor", "actuator-sensor", "average"}
    # One-against-one: 4 * 3 / 2 binary machines.
    assert len(model.named_steps["svm"].estimators_) == 6


def test_binary_machines_in_threads_equal_one_after_another():
    # the diagnosis fits the six one-against-one machines in threads (n_jobs=-1 under
    # joblib's threading backend): each is its own seeded liblinear problem
    import joblib
    X, y = _draw(_centres(3), 200, seed=4)
    serial = make_svm("linear", seed=5).fit(X, y)
    with joblib.parallel_config(backend="threading"):
        threaded = make_svm("linear", seed=5, n_jobs=-1).fit(X, y)
    for a, b in zip(serial.named_steps["svm"].estimators_, threaded.named_steps["svm"].estimators_):
        np.testing.assert_array_equal(a.coef_, b.coef_)
        np.testing.assert_array_equal(a.intercept_, b.intercept_)


@pytest.mark.parametrize("loss", ["squared_hinge", "hinge"])
def test_liblinear_matches_exact_linear_svc(loss):
    centres = _centres(3, shift=0.4)  # overlapping classes: the margin matters
    X, y = _draw(centres, 250, seed=4)
    fast = make_svm("linear", loss=loss, C=1.0, seed=0, max_iter=20000).fit(X, y)
    exact = make_exact_svm("linear", C=1.0).fit(X, y)
    Xq, yq = _draw(centres, 500, seed=5)
    agree = np.mean(fast.predict(Xq) == exact.predict(Xq))
    # Same QP up to the slack loss (L2 vs L1) and liblinear's regularised bias: the
    # decisions differ only for points very near a boundary (measured 0.98-0.99 agree).
    assert agree > 0.95
    acc_fast = class_accuracy(yq, fast.predict(Xq))["average"]
    acc_exact = class_accuracy(yq, exact.predict(Xq))["average"]
    assert abs(acc_fast - acc_exact) < 0.03  # measured 0.006 and 0.002


@pytest.mark.parametrize("name", ["knn", "cart", "mlp"])
def test_baselines_fit_small_problem(name):
    centres = _centres(5)
    X, y = _draw(centres, 150, seed=6)
    Xt, yt = _draw(centres, 150, seed=7)  # held out (on its own data CART scores 1.0)
    model = make_baseline(name, seed=0).fit(X, y)
    # measured on held-out points 0.94-1.0 average over six seeds (CART, MLP lowest)
    assert class_accuracy(yt, model.predict(Xt))["average"] > 0.9


def test_metrics_and_bad_options():
    y = np.array([0, 0, 1, 2, 3, 3])
    p = np.array([0, 1, 1, 2, 3, 0])
    acc = class_accuracy(y, p)
    assert acc["normal"] == 0.5 and acc["actuator"] == 1.0 and acc["actuator-sensor"] == 0.5
    assert acc["average"] == pytest.approx(0.75)
    cm = confusion(y, p)
    assert cm.sum() == 6 and cm[0, 1] == 1 and cm[3, 0] == 1
    with pytest.raises(ConfigError, match="kernel"):
        make_svm("poly")
    with pytest.raises(ConfigError, match="baseline"):
        make_baseline("svm")
    with pytest.raises(ConfigError, match="energies"):
        make_svm().fit(-np.ones((8, 12)), np.arange(8) % 4)
