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
(:class:`~sklearn.multiclass.OneVsOneClassifier`, or the same vote inside :class:`NystroemSVC`).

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
  (libsvm is O(n^2) to O(n^3)): 17-98 s for 50,000 of these samples, hours on 1.5 M.
  :class:`NystroemSVC` instead maps every sample onto ``n_components`` Nystroem
  features of the Gaussian kernel ``exp(-gamma |x - x'|^2)`` (Williams & Seeger 2001),
  one map for all six binary machines, and trains each machine as the L2 soft-margin
  SVM in that space by finite Newton steps in the primal (Keerthi & DeCoste 2005;
  Chapelle 2007): a rank-``n_components`` approximation of the kernel machine that
  uses every training sample (only the landmarks are a random subset), tested
  against libsvm's exact ``SVC(kernel="rbf")``. 1.5 M samples train in 10-16 s of CPU.

Baselines named in the paper (Sec. 1): k-NN, CART, and an ANN (multilayer perceptron).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.multiclass import OneVsOneClassifier
from sklearn.neighbors import KNeighborsClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, LinearSVC
from sklearn.tree import DecisionTreeClassifier

from robofdc.errors import bad
from robofdc.faults import CLASSES
from robofdc.gaussian_svm import NystroemSVC
from robofdc.params import check_choice, check_int, check_real

#: SVM kernels supported.
KERNELS: tuple[str, ...] = ("linear", "rbf")
#: Baseline classifiers supported.
BASELINES: tuple[str, ...] = ("knn", "cart", "mlp")

__all__ = ["BASELINES", "KERNELS", "LOSSES", "LogEnergy", "NystroemSVC", "class_accuracy",
           "confusion", "make_baseline", "make_exact_svm", "make_svm"]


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
        """Check ``floor`` and record the feature count of ``X`` (n_samples, n_features).

        Returns
        -------
        LogEnergy
            ``self``; nothing is learned (``y`` is ignored).
        """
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
    n_jobs : int, optional
        Threads of the k-NN neighbour search (-1: every core; the same neighbours).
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
