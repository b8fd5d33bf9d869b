"""SVM pipelines (paper Eq. 24-40) against libsvm's exact SVC, and the baselines."""

import numpy as np
import pytest

from robofdc.classify import (class_accuracy, confusion, make_baseline, make_exact_svm,
                              make_svm)
from robofdc.errors import ConfigError


def _energies(n_per_class, rng, shift=1.0):
    """Four classes of log-normal 'energies' (12 features), separable in log space."""
    centers = shift * rng.normal(size=(4, 12))
    X = np.concatenate([np.exp(c + 0.5 * rng.normal(size=(n_per_class, 12))) for c in centers])
    y = np.repeat(np.arange(4), n_per_class)
    return X, y


def test_linear_svm_pipeline_small_problem():
    rng = np.random.default_rng(0)
    X, y = _energies(300, rng)
    Xt, yt = _energies(300, np.random.default_rng(0))  # same centres, new draw below
    Xt = Xt * np.exp(0.1 * rng.normal(size=Xt.shape))
    model = make_svm("linear", seed=0).fit(X, y)
    acc = class_accuracy(yt, model.predict(Xt))
    assert acc["average"] > 0.97 and min(acc[c] for c in ("normal", "actuator", "sensor",
                                                          "actuator-sensor")) > 0.9
    assert set(acc) == {"normal", "actuator", "sensor", "actuator-sensor", "average"}
    # One-against-one: 4 * 3 / 2 binary machines.
    assert len(model.named_steps["svm"].estimators_) == 6


@pytest.mark.parametrize("loss", ["squared_hinge", "hinge"])
def test_liblinear_matches_exact_linear_svc(loss):
    rng = np.random.default_rng(3)
    X, y = _energies(250, rng, shift=0.4)  # overlapping classes: the margin matters
    fast = make_svm("linear", loss=loss, C=1.0, seed=0, max_iter=20000).fit(X, y)
    exact = make_exact_svm("linear", C=1.0).fit(X, y)
    Xq, _ = _energies(500, rng, shift=0.4)
    agree = np.mean(fast.predict(Xq) == exact.predict(Xq))
    # Same QP up to the slack loss (L2 vs L1) and liblinear's regularised bias: the
    # decisions differ only for points very near a boundary.
    assert agree > 0.9
    acc_fast = class_accuracy(y, fast.predict(X))["average"]
    acc_exact = class_accuracy(y, exact.predict(X))["average"]
    assert abs(acc_fast - acc_exact) < 0.03


def test_nystroem_rbf_matches_exact_rbf_svc():
    # Classes that are not linearly separable in log space: nested shells.
    rng = np.random.default_rng(4)
    n = 400
    z = rng.normal(size=(4 * n, 12))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    y = np.repeat(np.arange(4), n)
    radius = (1.0 + y + 0.25 * rng.normal(size=y.size))[:, None]
    X = np.exp(radius * z)
    Xq = X[1::2]
    yq = y[1::2]
    X, y = X[::2], y[::2]
    exact = make_exact_svm("rbf", C=10.0).fit(X, y)
    approx = make_svm("rbf", C=10.0, n_components=300, seed=0).fit(X, y)
    linear = make_svm("linear", C=10.0, seed=0).fit(X, y)
    acc = {k: class_accuracy(yq, m.predict(Xq))["average"]
           for k, m in (("exact", exact), ("approx", approx), ("linear", linear))}
    agree = np.mean(exact.predict(Xq) == approx.predict(Xq))
    assert acc["exact"] > acc["linear"] + 0.1      # the problem needs the kernel
    assert abs(acc["approx"] - acc["exact"]) < 0.04  # rank-300 Nystroem of a 800-point kernel
    assert agree > 0.9


@pytest.mark.parametrize("name", ["knn", "cart", "mlp"])
def test_baselines_fit_small_problem(name):
    rng = np.random.default_rng(5)
    X, y = _energies(150, rng, shift=2.0)
    model = make_baseline(name, seed=0).fit(X, y)
    assert class_accuracy(y, model.predict(X))["average"] > 0.9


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
