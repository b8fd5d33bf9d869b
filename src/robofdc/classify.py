"""Fault classifiers: soft-margin SVM (paper Eq. 24-40), one-against-one, and baselines.

Every classifier is a scikit-learn :class:`~sklearn.pipeline.Pipeline` whose first two
steps put the residual energies on a common scale:

1. :class:`LogEnergy` -- ``log10(E)``. Energies span many decades (position energies
   ~1e-9 rad^2, torque energies ~1e-2 (N*m)^2, faults multiply them by factors) and
   are positive; their logarithm makes a multiplicative change an additive one, which
   a linear decision function can threshold;
2. :class:`~sklearn.preprocessing.StandardScaler` -- zero mean, unit variance per
   feature, fitted on the training set only (inside the pipeline, so no leak).

The SVM is one-against-one over the four classes (paper Sec. 1, [25]): one binary
soft-margin SVM per pair of classes (6 for 4 classes), prediction by vote
(:class:`~sklearn.multiclass.OneVsOneClassifier`).

* ``kernel="linear"``: each binary machine is liblinear's
  :class:`~sklearn.svm.LinearSVC`. ``loss="hinge"`` is the L1 soft margin of Eq. 25
  exactly, solved in the dual (Eq. 29-32) by coordinate descent; on overlapping
  classes it needs ~30 s per 750 k-sample binary problem and often hits its iteration
  limit. The default ``loss="squared_hinge"`` penalises the squared slacks
  (``C sum theta_i^2``, the L2 soft margin) and is solved in the primal by a trust-region
  Newton method in ~4 s for the same problem; both give the hyperplanes of libsvm's
  exact ``SVC(kernel="linear")`` to within a fraction of a percent of predictions
  (tested).
* ``kernel="rbf"``: an exact Gaussian-kernel SVC needs the n x n kernel matrix
  (libsvm is O(n^2) to O(n^3)): hours on 1.5 M samples. Instead each binary machine
  maps its own training pair into ``n_components`` Nystroem features of the Gaussian
  kernel ``exp(-gamma |x - x'|^2)`` (Williams & Seeger 2001) and trains a linear SVM
  on them: a rank-``n_components`` approximation of the same QP (tested against exact
  ``SVC(kernel="rbf")``). Every training sample is used; nothing is subsampled except
  the ``n_components`` landmark points of the approximation.

Baselines named in the paper (Sec. 1): k-NN, CART, and an ANN (multilayer perceptron).
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eigh
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.multiclass import OneVsOneClassifier
from sklearn.neighbors import KNeighborsClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, LinearSVC
from sklearn.tree import DecisionTreeClassifier
from threadpoolctl import threadpool_limits

from robofdc.errors import bad
from robofdc.faults import CLASSES
from robofdc.params import check_choice, check_int, check_real

#: SVM kernels supported.
KERNELS: tuple[str, ...] = ("linear", "rbf")
#: Baseline classifiers supported.
BASELINES: tuple[str, ...] = ("knn", "cart", "mlp")


class LogEnergy(TransformerMixin, BaseEstimator):
    """``log10(max(E, floor))`` of non-negative energies, element-wise.

    Parameters
    ----------
    floor : float
        Smallest energy kept, in the feature's unit; guards against ``log(0)`` for a
        residual that is exactly zero over a window (a noise-free simulation).
    """

    def __init__(self, floor: float = 1e-30) -> None:
        self.floor = floor

    def fit(self, X, y=None) -> "LogEnergy":
        check_real("floor", self.floor, low=0.0, low_open=True)
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X) -> np.ndarray:
        """``X`` of shape (n_samples, n_features) -> same shape, log10 units."""
        X = np.asarray(X, dtype=float)
        if np.any(X < 0) or not np.all(np.isfinite(X)):
            raise bad("X", "finite, non-negative energies", "negative or non-finite values")
        return np.log10(np.maximum(X, self.floor))


def _scaling() -> list[tuple[str, object]]:
    return [("log", LogEnergy()), ("scale", StandardScaler())]


#: SVM slack penalties supported (see module docs).
LOSSES: tuple[str, ...] = ("squared_hinge", "hinge")


def make_svm(kernel: str = "linear", *, C: float = 1.0, loss: str = "squared_hinge",
             n_components: int = 200,
             gamma: float | None = None, max_iter: int = 2000, tol: float = 1e-4,
             seed: int = 0, n_jobs: int | None = None) -> Pipeline:
    """Soft-margin SVM, one-against-one over the fault classes, with log + scaling.

    Parameters
    ----------
    kernel : {"linear", "rbf"}
        ``"rbf"`` is the Gaussian kernel: :class:`NystroemSVC` (see module docs).
    C : float
        Penalty of the slack variables (paper Eq. 25, the coefficient written as an
        empty-set sign by the OCR).
    loss : {"squared_hinge", "hinge"}
        L2 soft margin (primal solver, fast) or the L1 soft margin of Eq. 25 (dual
        solver; linear kernel only).
    n_components : int
        Nystroem landmarks (``kernel="rbf"`` only).
    gamma : float, optional
        Gaussian kernel width ``exp(-gamma |x - x'|^2)`` on standardised log
        energies; default ``1 / n_features`` (scikit-learn's ``"scale"`` on unit
        variance features).
    max_iter : int
        liblinear iteration limit per binary machine (linear kernel; the Gaussian
        machines stop by their own Newton criterion).
    tol : float
        liblinear stopping tolerance (linear kernel).
    seed : int
        Seed of liblinear's coordinate order and of the Nystroem landmarks.
    n_jobs : int, optional
        Binary machines trained in parallel (linear kernel).

    Returns
    -------
    Pipeline
        ``log -> scale -> svm``; ``fit(X, y)`` with X of shape (n_samples, n_features)
        of energies and y class indices.
    """
    kernel = check_choice("kernel", kernel, KERNELS)
    C = check_real("C", C, low=0.0, low_open=True)
    max_iter = check_int("max_iter", max_iter, low=1)
    loss = check_choice("loss", loss, LOSSES)
    if kernel == "rbf":
        if loss != "squared_hinge":
            raise bad("loss", "squared_hinge with the rbf kernel (its Newton solver needs "
                      "a differentiable loss)", loss)
        n_components = check_int("n_components", n_components, low=1)
        if gamma is not None:
            gamma = check_real("gamma", gamma, low=0.0, low_open=True)
        svm = NystroemSVC(n_components, gamma=gamma, C=C, random_state=seed)
        return Pipeline(_scaling() + [("svm", svm)])
    # liblinear solves squared_hinge in the primal (n_samples >> n_features) and
    # hinge only in the dual.
    linear = LinearSVC(C=C, loss=loss, dual=(loss == "hinge"), tol=tol, max_iter=max_iter,
                       random_state=seed)
    return Pipeline(_scaling() + [("svm", OneVsOneClassifier(linear, n_jobs=n_jobs))])


def make_exact_svm(kernel: str = "linear", *, C: float = 1.0, gamma: float | None = None
                   ) -> Pipeline:
    """libsvm's exact ``SVC`` (one-against-one) with the same scaling: small problems only.

    The reference the scalable :func:`make_svm` is validated against.
    """
    kernel = check_choice("kernel", kernel, KERNELS)
    svc = SVC(kernel=kernel, C=C, gamma="scale" if gamma is None else gamma,
              decision_function_shape="ovo", cache_size=500)
    return Pipeline(_scaling() + [("svm", svc)])


# --- Gaussian kernel: one shared Nystroem map, binary machines trained in the primal ----

#: Eigenvalues of the landmark kernel matrix below this fraction of the largest are
#: dropped from the Nystroem map: their directions carry no more than float32 rounding
#: of the kernel values (the training features are float32) and only ill-condition it.
EIG_RTOL = 1e-6
#: Rows transformed at a time: bounds the temporaries of the kernel evaluation
#: (CHUNK x n_components) and keeps them in cache.
CHUNK = 4096


def _gauss_kernel(X: np.ndarray, L: np.ndarray, gamma: float, dtype=np.float64) -> np.ndarray:
    """``exp(-gamma |x - l|^2)`` of shape (len(X), len(L)), computed in ``dtype``.

    In float32 the distances ``|x|^2 + |l|^2 - 2 x.l`` carry a rounding error of about
    1e-7 ``(|x|^2 + |l|^2)``, a relative kernel error of ~1e-6 on standardised inputs:
    far below the error of the low-rank approximation itself.
    """
    Xd, Ld = X.astype(dtype, copy=False), L.astype(dtype, copy=False)
    K = Xd @ Ld.T
    K *= 2.0 * gamma
    K -= (gamma * np.einsum("ij,ij->i", Xd, Xd))[:, None]
    K -= (gamma * np.einsum("ij,ij->i", Ld, Ld))[None, :]
    np.minimum(K, 0.0, out=K)
    return np.exp(K, out=K)


def _ovo_votes(dec: np.ndarray, pairs: np.ndarray, n_classes: int) -> np.ndarray:
    """Votes plus tie-breaking confidences of one-against-one machines, as scikit-learn's
    ``OneVsOneClassifier.decision_function``: machine ``(i, j)`` votes for ``j`` when its
    decision is > 0, else for ``i``; the summed decisions, squashed into (-1/3, 1/3),
    break ties."""
    votes = np.zeros((dec.shape[0], n_classes))
    conf = np.zeros_like(votes)
    for k, (i, j) in enumerate(pairs):
        pos = dec[:, k] > 0
        votes[~pos, i] += 1
        votes[pos, j] += 1
        conf[:, i] -= dec[:, k]
        conf[:, j] += dec[:, k]
    return votes + conf / (3.0 * (np.abs(conf) + 1.0))


class _Block(NamedTuple):
    """The training samples of one class in the Nystroem feature space."""

    phi: np.ndarray      # (n_c, k) float32 features
    gram: np.ndarray     # (k, k) float64, phi^T phi
    total: np.ndarray    # (k,) float64, column sums of phi


def _block(X: np.ndarray, landmarks: np.ndarray, gamma: float, proj: np.ndarray) -> _Block:
    """Features ``k(X, landmarks) @ proj`` (float32) and their Gram matrix and sums,
    chunk by chunk (float32 products, float64 sums)."""
    k = proj.shape[1]
    phi = np.empty((X.shape[0], k), dtype=np.float32)
    gram, total = np.zeros((k, k)), np.zeros(k)
    proj32 = proj.astype(np.float32)
    for s in range(0, X.shape[0], CHUNK):
        f = phi[s:s + CHUNK]
        np.matmul(_gauss_kernel(X[s:s + CHUNK], landmarks, gamma, np.float32), proj32, out=f)
        gram += f.T @ f
        total += f.sum(axis=0, dtype=np.float64)
    return _Block(phi, gram, total)


def _newton_l2svm(neg: _Block, pos: _Block, C: float, tol: float, max_iter: int
                  ) -> tuple[np.ndarray, int, bool]:
    """Binary L2 soft-margin SVM in the primal by finite Newton steps.

    Minimises ``w.w / 2 + C sum_i max(0, 1 - y_i (w.phi_i + b))^2`` over ``(w, b)``
    (``y = -1`` for ``neg``, ``+1`` for ``pos``; the bias is not penalised) as in
    Keerthi & DeCoste (2005), Chapelle (2007): on the current active set (the samples
    with ``y f < 1``) the objective is quadratic; one Newton step minimises it, an exact
    line search along the step keeps the true objective decreasing, and the active set
    is updated. The Hessian ``I + 2C sum_active z z^T`` (``z = [phi, 1]``) starts from
    the class Gram matrices (every sample is active at ``w = 0``) and is then updated
    with the samples that enter or leave the active set only.

    Returns
    -------
    v : ndarray of shape (k + 1,)
        ``[w, b]``.
    n_iter : int
    converged : bool
        The relative gradient norm reached ``tol``, or a full step left the active set
        unchanged (the optimum of a piecewise quadratic), or the steps fell to the
        rounding of the float32 features.
    """
    k = neg.phi.shape[1]
    n0 = neg.phi.shape[0]
    y = np.concatenate([np.full(n0, -1.0), np.ones(pos.phi.shape[0])])
    M = np.zeros((k + 1, k + 1))  # sum over the active set of z z^T
    r = np.zeros(k + 1)           # sum over the active set of y z
    for blk, sign in ((neg, -1.0), (pos, 1.0)):
        n = blk.phi.shape[0]
        M[:k, :k] += blk.gram
        M[:k, k] += blk.total
        M[k, :k] += blk.total
        M[k, k] += n
        r[:k] += sign * blk.total
        r[k] += sign * n
    reg = np.ones(k + 1)
    reg[k] = 0.0  # free bias
    v = np.zeros(k + 1)
    margin = np.zeros(y.size)            # y_i f(x_i)
    active = np.ones(y.size, dtype=bool)  # margin < 1
    step = np.empty(y.size)
    g0 = np.linalg.norm(2.0 * C * r)
    for it in range(1, max_iter + 1):
        H = 2.0 * C * M
        H[np.diag_indices_from(H)] += reg
        d = cho_solve(cho_factor(H), 2.0 * C * r) - v
        d32 = d[:k].astype(np.float32)
        np.matmul(neg.phi, d32, out=step[:n0], casting="unsafe")
        np.matmul(pos.phi, d32, out=step[n0:], casting="unsafe")
        step += d[k]
        step *= y                         # change of the margins per unit t
        t = _line_search(margin, step, active, float(d[:k] @ v[:k]), float(d[:k] @ d[:k]), C)
        v += t * d
        margin += t * step
        now = margin < 1.0
        flip = np.flatnonzero(now != active)
        for s in range(0, flip.size, CHUNK):
            idx = flip[s:s + CHUNK]
            for blk, lo, hi in ((neg, 0, n0), (pos, n0, y.size)):
                sel = idx[(idx >= lo) & (idx < hi)]
                if sel.size == 0:
                    continue
                z = blk.phi[sel - lo]
                sign = np.where(now[sel], 1.0, -1.0).astype(np.float32)  # enters / leaves
                zs = sign @ z
                M[:k, :k] += (z.T * sign) @ z
                M[:k, k] += zs
                M[k, :k] += zs
                M[k, k] += sign.sum()
                r[:k] += y[lo] * zs
                r[k] += y[lo] * sign.sum()
        active = now
        g = (2.0 * C * M) @ v + reg * v - 2.0 * C * r
        stalled = t * np.linalg.norm(d) <= 1e-9 * (1.0 + np.linalg.norm(v))  # float rounding
        if (np.linalg.norm(g) <= tol * g0 or stalled
                or (flip.size == 0 and abs(t - 1.0) < 0.05)):
            return v, it, True
    return v, max_iter, False


def _line_search(a: np.ndarray, b: np.ndarray, active: np.ndarray, dRv: float, dRd: float,
                 C: float) -> float:
    """Exact minimiser ``t >= 0`` of ``t dRv + t^2 dRd / 2 + C sum max(0, 1 - a - t b)^2``
    (the objective along the Newton step; ``a`` the margins, ``b`` their change).

    Its derivative ``f'(t) = dRv + t dRd - 2C sum_{a + t b < 1} b (1 - a - t b)`` is
    continuous, piecewise linear and non-decreasing: bracket its root by doubling from
    the full step ``t = 1``, then walk the breakpoints ``(1 - a_i) / b_i`` inside the
    bracket in order (Keerthi & DeCoste 2005).
    """
    def piece(m):  # f'(t) = A + t B while the active set is m
        bm = b[m]
        return dRv - 2.0 * C * float(bm @ (1.0 - a[m])), dRd + 2.0 * C * float(bm @ bm)

    lo, hi = 0.0, 1.0
    while True:
        A, B = piece(a + hi * b < 1.0)
        if A + hi * B >= 0.0 or hi >= 2.0 ** 30:
            break
        lo, hi = hi, 2.0 * hi
    A, B = piece(active if lo == 0.0 else a + lo * b < 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = (1.0 - a) / b
    cross = np.flatnonzero((tau > lo) & (tau < hi))
    cross = cross[np.argsort(tau[cross])]
    bc, ac = b[cross], a[cross]
    leave = np.where(bc > 0.0, 2.0 * C, -2.0 * C)  # b > 0: leaves the active set
    As = A + np.concatenate([[0.0], np.cumsum(leave * bc * (1.0 - ac))])
    Bs = B - np.concatenate([[0.0], np.cumsum(leave * bc * bc)])
    starts = np.concatenate([[lo], tau[cross]])
    ends = np.concatenate([tau[cross], [hi]])
    j = int(np.argmax(As + ends * Bs >= 0.0)) if np.any(As + ends * Bs >= 0.0) else ends.size - 1
    t = -As[j] / Bs[j] if Bs[j] > 0.0 else starts[j]
    return float(min(max(t, starts[j]), ends[j]))


class NystroemSVC(ClassifierMixin, BaseEstimator):
    """One-against-one Gaussian-kernel soft-margin SVM for many samples.

    The Gaussian kernel ``k(x, x') = exp(-gamma |x - x'|^2)`` is approximated by the
    Nystroem map of ``n_components`` landmarks drawn at random from the training set
    (Williams & Seeger 2001), one map shared by every binary machine. Each binary
    machine (one per pair of classes, paper Eq. 24-40) is the L2 soft-margin SVM
    ``min w.w / 2 + C sum theta_i^2`` in that feature space, trained in the primal by
    finite Newton steps (Keerthi & DeCoste 2005; Chapelle 2007), which suits many
    samples of few features: each step costs one pass over the samples plus a solve in
    ``n_components + 1`` unknowns. Its decision function is a kernel expansion over the
    landmarks, ``f(x) = sum_j coef_j k(landmark_j, x) + b``; prediction is by vote as
    :class:`~sklearn.multiclass.OneVsOneClassifier` (machine ``(i, j)`` votes ``j`` when
    ``f > 0``, summed decisions break ties).

    Training features are float32 and made in chunks: the memory is about
    ``4 n_samples n_components`` bytes (1.2 GB for 1.5 M samples and 200 components).

    Parameters
    ----------
    n_components : int
        Landmarks (at most the number of training samples).
    gamma : float, optional
        Kernel width on the input's scale; default ``1 / n_features``.
    C : float
        Slack penalty.
    tol : float
        Newton stops when the gradient norm falls below ``tol`` times its value at
        ``w = 0``, or when the active set no longer changes.
    max_iter : int
        Newton steps per binary machine.
    random_state : int
        Seed of the landmark draw.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    pairs_ : ndarray of shape (n_machines, 2)
        Class indices ``(i, j)``, ``i < j``, of each binary machine (``j`` positive).
    landmarks_ : ndarray of shape (n_components, n_features)
    gamma_ : float
    coef_ : ndarray of shape (n_machines, n_components)
        Kernel-expansion coefficients of each machine over the landmarks.
    intercept_ : ndarray of shape (n_machines,)
    rank_ : int
        Eigen-directions of the landmark kernel matrix kept (``EIG_RTOL``).
    n_iter_ : ndarray of shape (n_machines,), int
    """

    def __init__(self, n_components: int = 200, *, gamma: float | None = None, C: float = 1.0,
                 tol: float = 1e-4, max_iter: int = 100, random_state: int = 0) -> None:
        self.n_components = n_components
        self.gamma = gamma
        self.C = C
        self.tol = tol
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X, y) -> "NystroemSVC":
        """Train on ``X`` of shape (n_samples, n_features), ``y`` of shape (n_samples,)."""
        n_comp = check_int("n_components", self.n_components, low=1)
        C = check_real("C", self.C, low=0.0, low_open=True)
        tol = check_real("tol", self.tol, low=0.0, low_open=True)
        max_iter = check_int("max_iter", self.max_iter, low=1)
        X = np.asarray(X, dtype=float)
        y = np.asarray(y)
        if X.ndim != 2 or y.shape != (X.shape[0],):
            raise bad("X, y", "X of shape (n_samples, n_features) and y of shape "
                      "(n_samples,)", (X.shape, y.shape))
        self.gamma_ = (1.0 / X.shape[1] if self.gamma is None else
                       check_real("gamma", self.gamma, low=0.0, low_open=True))
        self.classes_, yi = np.unique(y, return_inverse=True)
        if self.classes_.size < 2:
            raise bad("y", "at least two classes", self.classes_.tolist())
        self.n_features_in_ = X.shape[1]
        # One BLAS thread throughout: on the shared 2-core machine OpenBLAS's threads
        # spin waiting for a busy core (a threaded 200 x 200 Cholesky took 0.3 s, a
        # float32 Gram update 25 times the CPU of one thread); one thread is as fast
        # for these memory-bound passes and leaves the other core free.
        with threadpool_limits(limits=1, user_api="blas"):
            return self._fit(X, yi, n_comp, C, tol, max_iter)

    def _fit(self, X, yi, n_comp, C, tol, max_iter) -> "NystroemSVC":
        rng = np.random.default_rng(self.random_state)
        pick = np.sort(rng.choice(X.shape[0], min(n_comp, X.shape[0]), replace=False))
        self.landmarks_ = X[pick].copy()
        # Nystroem map phi(x) = k(x, L) U_r / sqrt(lam_r) over the kept eigenpairs of K_LL.
        lam, U = eigh(_gauss_kernel(self.landmarks_, self.landmarks_, self.gamma_))
        keep = lam > EIG_RTOL * lam[-1]
        proj = U[:, keep] / np.sqrt(lam[keep])
        self.rank_ = int(keep.sum())
        blocks = [_block(X[yi == c], self.landmarks_, self.gamma_, proj)
                  for c in range(self.classes_.size)]
        self.pairs_ = np.array([(i, j) for i in range(self.classes_.size)
                                for j in range(i + 1, self.classes_.size)], dtype=np.int64)
        coef, icpt, n_iter = [], [], []
        for i, j in self.pairs_:
            v, it, ok = _newton_l2svm(blocks[i], blocks[j], C, tol, max_iter)
            if not ok:
                warnings.warn(f"NystroemSVC: machine {self.classes_[i]} vs "
                              f"{self.classes_[j]} did not converge in {max_iter} Newton "
                              "steps", ConvergenceWarning, stacklevel=2)
            coef.append(proj @ v[:-1])
            icpt.append(v[-1])
            n_iter.append(it)
        self.coef_ = np.array(coef)
        self.intercept_ = np.array(icpt)
        self.n_iter_ = np.array(n_iter, dtype=np.int64)
        return self

    def pair_decision_function(self, X) -> np.ndarray:
        """Decision of every binary machine, shape (n_samples, n_machines)."""
        X = np.asarray(X, dtype=float)
        out = np.empty((X.shape[0], self.pairs_.shape[0]))
        for s in range(0, X.shape[0], CHUNK):
            out[s:s + CHUNK] = _gauss_kernel(X[s:s + CHUNK], self.landmarks_,
                                             self.gamma_) @ self.coef_.T
        return out + self.intercept_

    def decision_function(self, X) -> np.ndarray:
        """Votes plus tie-break confidences, shape (n_samples, n_classes), as
        :meth:`sklearn.multiclass.OneVsOneClassifier.decision_function`."""
        return _ovo_votes(self.pair_decision_function(X), self.pairs_, self.classes_.size)

    def predict(self, X) -> np.ndarray:
        """Class of each row of ``X`` (the most votes)."""
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]


def make_baseline(name: str, *, seed: int = 0, knn_neighbors: int = 5,
                  mlp_hidden: int = 32, n_jobs: int | None = None) -> Pipeline:
    """A baseline classifier the paper names (Sec. 1), with the SVM's scaling.

    Parameters
    ----------
    name : {"knn", "cart", "mlp"}
        k-nearest neighbours (Euclidean, on standardised log energies), CART decision
        tree (Gini, unpruned), or a one-hidden-layer perceptron (ReLU, Adam, early
        stopping on a 10 % validation split).
    seed : int
        Seed of the tree's tie breaks and of the MLP's initialisation.
    knn_neighbors : int
    mlp_hidden : int
        Hidden units of the MLP.
    """
    name = check_choice("baseline", name, BASELINES)
    if name == "knn":
        est = KNeighborsClassifier(n_neighbors=check_int("knn_neighbors", knn_neighbors, low=1),
                                   n_jobs=n_jobs)
    elif name == "cart":
        est = DecisionTreeClassifier(random_state=seed)
    else:
        est = MLPClassifier(hidden_layer_sizes=(check_int("mlp_hidden", mlp_hidden, low=1),),
                            early_stopping=True, max_iter=200, random_state=seed)
    return Pipeline(_scaling() + [(name, est)])


def class_accuracy(y_true: np.ndarray, y_pred: np.ndarray,
                   classes: tuple[str, ...] = CLASSES) -> dict[str, float]:
    """Per-class accuracy (recall) and their mean, as in the paper's Table 3.

    Parameters
    ----------
    y_true, y_pred : ndarray of shape (n_samples,), int
        Class indices into ``classes``.

    Returns
    -------
    dict
        ``{class name: fraction of that class's samples predicted as it, ...,
        "average": mean over the classes}``, fractions in 0..1. A class absent from
        ``y_true`` gets NaN and is left out of the average.
    """
    y_true = np.asarray(y_true)
    y_pred = np.asarray(y_pred)
    out: dict[str, float] = {}
    for i, name in enumerate(classes):
        m = y_true == i
        out[name] = float(np.mean(y_pred[m] == i)) if m.any() else float("nan")
    vals = [v for v in out.values() if np.isfinite(v)]
    out["average"] = float(np.mean(vals)) if vals else float("nan")
    return out


def confusion(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int = len(CLASSES)
              ) -> np.ndarray:
    """Confusion counts, shape (n_classes, n_classes): row = true class, column = predicted."""
    idx = np.asarray(y_true, dtype=np.int64) * n_classes + np.asarray(y_pred, dtype=np.int64)
    return np.bincount(idx, minlength=n_classes * n_classes).reshape(n_classes, n_classes)
