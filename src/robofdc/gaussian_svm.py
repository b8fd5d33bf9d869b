"""The Gaussian-kernel soft-margin SVM for many samples and few features.

:class:`NystroemSVC` is the one-against-one SVM of paper Eq. 24-40 with the Gaussian
kernel of Sec. 3.2, made to train on the paper's 1.5 M samples: one Nystroem map of
``n_components`` landmarks (Williams & Seeger 2001) shared by the binary machines,
each machine the L2 soft-margin SVM in that feature space, solved in the primal by
finite Newton steps with an exact line search (Keerthi & DeCoste 2005; Chapelle 2007).
Memory is about ``4 n_samples n_components`` bytes; no n x n matrix is formed.
``robofdc.classify.make_svm("rbf")`` puts it behind the log-energy scaling;
``docs/diagnosis.md`` gives its validation against libsvm's exact ``SVC``.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eigh
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import threadpool_limits

from robofdc.errors import bad
from robofdc.params import check_int, check_real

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
        with threadpool_limits(limits=1, user_api="blas"):  # as in fit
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
