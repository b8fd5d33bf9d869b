"""robofdc.gaussian_svm: the Gaussian-kernel SVM against libsvm's exact SVC, its Newton
solver against scipy's optimisers, its vote against scikit-learn's one-against-one."""

import numpy as np
import pytest

from robofdc.classify import class_accuracy, make_exact_svm, make_svm
from robofdc.errors import ConfigError


def _faults(n_per_class, seed):
    """Real-shaped energies: 6 position + 6 torque energies per window, log-normal noise;
    a fault on a random joint raises that joint's torque energy (actuator), its
    position energy (sensor, with a smaller torque trace) or both, by a random factor.
    Which joint is faulty varies, so no hyperplane separates the classes well."""
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(4), n_per_class)
    log_e = 0.3 * rng.normal(size=(y.size, 12)) + np.r_[np.full(6, -9.0), np.full(6, -2.0)]
    joint = rng.integers(0, 6, size=y.size)
    rise = rng.uniform(0.3, 1.5, size=y.size)
    act, sen = (y == 1) | (y == 3), (y == 2) | (y == 3)
    log_e[act, 6 + joint[act]] += rise[act]
    log_e[sen, joint[sen]] += rise[sen]
    log_e[sen, 6 + joint[sen]] += 0.3 * rise[sen]
    return 10.0 ** log_e, y


def test_gaussian_svm_matches_exact_rbf_svc():
    """NystroemSVC (one shared map, primal L2 machines) against libsvm's exact
    Gaussian SVC (L1 soft margin, Eq. 25) on the same data, gamma and C."""
    X, y = _faults(750, seed=1)
    Xq, yq = _faults(2500, seed=2)  # held out
    exact = make_exact_svm("rbf", C=1.0).fit(X, y)
    approx = make_svm("rbf", C=1.0, n_components=200, seed=0).fit(X, y)
    linear = make_svm("linear", C=1.0, seed=0).fit(X, y)
    pe, pa = exact.predict(Xq), approx.predict(Xq)
    acc = {k: class_accuracy(yq, p)["average"]
           for k, p in (("exact", pe), ("approx", pa), ("linear", linear.predict(Xq)))}
    assert acc["exact"] > acc["linear"] + 0.1      # the problem needs the kernel
    # Same kernel and C; the machines differ in the slack loss (squared vs L1 hinge)
    # and by the rank-200 approximation of the 3,000-point kernel matrix.
    assert abs(acc["approx"] - acc["exact"]) < 0.005
    assert np.mean(pe == pa) > 0.9


def _l2svm_objective(v, X, y, C):
    m = np.maximum(0.0, 1.0 - y * (X @ v[:-1] + v[-1]))
    f = 0.5 * v[:-1] @ v[:-1] + C * np.sum(m * m)
    gz = -2.0 * C * y * m
    return f, np.concatenate([v[:-1] + X.T @ gz, [gz.sum()]])


def test_newton_solver_reaches_the_l2_svm_optimum():
    """The binary machine's finite Newton solution is the minimiser of the L2
    soft-margin primal (bias unpenalised) that scipy's L-BFGS finds."""
    from scipy.optimize import minimize

    from robofdc.gaussian_svm import _Block, _newton_l2svm
    rng = np.random.default_rng(0)
    X = rng.normal(size=(3000, 20)).astype(np.float32)
    y = np.where(X @ rng.normal(size=20) + 0.5 + 2.0 * rng.normal(size=3000) > 0, 1.0, -1.0)
    neg, pos = (_Block(p, p.T.astype(float) @ p, p.sum(axis=0, dtype=float))
                for p in (X[y < 0], X[y > 0]))
    for C in (0.1, 10.0):
        v, n_iter, ok = _newton_l2svm(neg, pos, C, 1e-6, 50)
        assert ok and n_iter < 20
        Xs = np.concatenate([X[y < 0], X[y > 0]]).astype(float)
        ys = np.sort(y)
        ref = minimize(_l2svm_objective, np.zeros(21), args=(Xs, ys, C), jac=True,
                       method="L-BFGS-B", options={"maxiter": 10000, "gtol": 1e-9,
                                                   "ftol": 1e-15})
        f = _l2svm_objective(v, Xs, ys, C)[0]
        # float32 features: the optimum agrees to float32 rounding of the data
        assert f <= ref.fun * (1 + 1e-7)
        np.testing.assert_allclose(v, ref.x, atol=1e-4 * np.abs(ref.x).max())


def test_line_search_is_the_exact_minimiser():
    """The breakpoint walk finds the minimiser of the piecewise quadratic along a step
    that a bounded scalar minimiser finds (to its tolerance)."""
    from scipy.optimize import minimize_scalar

    from robofdc.gaussian_svm import _line_search
    rng = np.random.default_rng(1)
    for trial in range(20):
        a, b = rng.normal(size=500) * 2, rng.normal(size=500)
        dRv, dRd, C = -abs(rng.normal()) * 50, abs(rng.normal()) * 10, 10.0 ** rng.uniform(-1, 1)

        def f(t):
            return t * dRv + 0.5 * t * t * dRd + C * np.sum(np.maximum(0.0, 1 - a - t * b) ** 2)

        t = _line_search(a, b, a < 1.0, dRv, dRd, C)
        ref = minimize_scalar(f, bounds=(0.0, 1e3), method="bounded",
                              options={"xatol": 1e-10})
        assert f(t) <= f(ref.x) + 1e-9 * abs(f(ref.x)), trial
        assert t == pytest.approx(ref.x, abs=1e-6), trial


def test_vote_is_one_vs_one_classifiers():
    """NystroemSVC votes exactly as scikit-learn's OneVsOneClassifier over the same
    binary decisions (ties broken by the summed decisions)."""
    from sklearn.multiclass import OneVsOneClassifier
    from sklearn.svm import LinearSVC

    from robofdc.gaussian_svm import _ovo_votes
    X, y = _faults(100, seed=4)
    Z = np.log10(X)
    ovo = OneVsOneClassifier(LinearSVC()).fit(Z, y)
    dec = np.stack([e.decision_function(Z) for e in ovo.estimators_], axis=1)
    pairs = np.array([(i, j) for i in range(4) for j in range(i + 1, 4)])
    votes = np.zeros((Z.shape[0], 4), dtype=int)
    for k, (i, j) in enumerate(pairs):
        np.add.at(votes, (np.arange(Z.shape[0]), np.where(dec[:, k] > 0, j, i)), 1)
    top2 = np.sort(votes, axis=1)[:, -2:]
    assert np.any(top2[:, 0] == top2[:, 1])  # tied votes, where the confidences decide
    np.testing.assert_allclose(_ovo_votes(dec, pairs, 4), ovo.decision_function(Z),
                               rtol=1e-12, atol=1e-12)


def test_gaussian_svm_chunks_and_attributes(monkeypatch):
    """Chunked transforms give the same machines as one chunk; one map for the six
    machines, a kernel expansion over the landmarks."""
    import robofdc.gaussian_svm as gaussian_svm
    X, y = _faults(300, seed=3)
    one = make_svm("rbf", n_components=50, seed=0).fit(X, y)
    monkeypatch.setattr(gaussian_svm, "CHUNK", 37)
    many = make_svm("rbf", n_components=50, seed=0).fit(X, y)
    a, b = one.named_steps["svm"], many.named_steps["svm"]
    np.testing.assert_allclose(a.coef_, b.coef_, rtol=1e-4, atol=1e-6 * np.abs(a.coef_).max())
    np.testing.assert_array_equal(one.predict(X), many.predict(X))
    assert a.landmarks_.shape == (50, 12) and a.coef_.shape == (6, 50)
    assert a.pairs_.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    # more landmarks than samples: every sample is one
    small = make_svm("rbf", n_components=500, seed=0).fit(X[::30], y[::30])
    assert small.named_steps["svm"].landmarks_.shape == (40, 12)


@pytest.mark.parametrize("kwargs,match", [
    ({"gamma": -1.0}, "gamma"), ({"gamma": 0.0}, "gamma"), ({"n_components": 0}, "n_components"),
    ({"C": 0.0}, "C"), ({"loss": "hinge"}, "loss"),
])
def test_gaussian_svm_bad_parameters(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        make_svm("rbf", **kwargs).fit(*_faults(10, seed=0))
