"""The classical baseline of Table 3: thresholds on the generalized-momentum residual.

What a practitioner would run instead of an SVM: the momentum residual ``r`` of the
nominal model (with the torque network, as the NHVSO has it) and the
position-innovation step ``d`` (:mod:`robofdc.detection.momentum`), two statistics per
window and joint (:func:`robofdc.detection.momentum.window_statistics`):

* ``T_j = |mean r_j|`` over the window's last ``min_fault_s`` (where an onset window's
  fault is always on): a *persistent* torque the model does not explain;
* ``S_j = max |d_j|`` over the window: a one-tick *step* of the measured position.

Thresholds are the ``quantile`` (:data:`CLASSICAL_QUANTILE`) of each statistic per
joint over the **fault-free windows of the training runs** only; the rule
(:func:`rule_classes`) is

==================  ==================  =================
any ``T_j > h_T``   any ``S_j > h_S``   class
==================  ==================  =================
no                  no                  normal
yes                 no                  actuator
no                  yes                 sensor
yes                 yes                 actuator-sensor
==================  ==================  =================
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robofdc.classify import class_accuracy, confusion
from robofdc.errors import bad
from robofdc.params import check_real

#: Threshold quantile of the fault-free training windows (one false alarm per 1,000
#: fault-free windows and statistic, before the maximum over joints).
CLASSICAL_QUANTILE = 0.999
#: ``Dataset.classical`` keys and their units.
STATISTICS: dict[str, str] = {"torque": "N*m", "step": "rad"}


def rule_classes(torque_over: np.ndarray, step_over: np.ndarray) -> np.ndarray:
    """The rule table: class index from the two alarms of each window.

    Parameters
    ----------
    torque_over, step_over : ndarray of shape (n_windows,), bool

    Returns
    -------
    ndarray of shape (n_windows,), int8
        0 normal, 1 actuator, 2 sensor, 3 actuator-sensor (:data:`robofdc.faults.CLASSES`).
    """
    t = np.asarray(torque_over, dtype=bool)
    s = np.asarray(step_over, dtype=bool)
    return (t.astype(np.int8) + 2 * s.astype(np.int8)).astype(np.int8)


def fit_thresholds(stats: Mapping[str, np.ndarray], label: np.ndarray, train: np.ndarray,
                   quantile: float = CLASSICAL_QUANTILE) -> dict[str, np.ndarray]:
    """Per-joint thresholds from the fault-free windows of the training set.

    Parameters
    ----------
    stats : dict with ``"torque"`` and ``"step"`` -> ndarray of shape (n_windows, n_joints)
        Window statistics (N*m, rad).
    label : ndarray of shape (n_windows,)
    train : ndarray of int
        Training indices; only those with ``label == 0`` are used.
    quantile : float

    Returns
    -------
    dict with ``"torque"``, ``"step"`` -> ndarray of shape (n_joints,)
    """
    q = check_real("quantile", quantile, low=0.0, low_open=True, high=1.0)
    normal = np.asarray(train)[np.asarray(label)[train] == 0]
    if normal.size == 0:
        raise bad("train", "indices with fault-free (label 0) windows", "none")
    return {k: np.quantile(np.asarray(stats[k], dtype=float)[normal], q, axis=0)
            for k in STATISTICS}


def predict(stats: Mapping[str, np.ndarray], thresholds: Mapping[str, np.ndarray]
            ) -> np.ndarray:
    """Classes by :func:`rule_classes`: an alarm is any joint over its threshold."""
    over = {k: np.any(np.asarray(stats[k]) > np.asarray(thresholds[k]), axis=1)
            for k in STATISTICS}
    return rule_classes(over["torque"], over["step"])


def observable_scores(y: np.ndarray, pred: np.ndarray, observable: np.ndarray | None
                      ) -> dict[str, Any]:
    """``accuracy_observable`` and ``confusion_observable`` of predictions on the
    windows flagged observable (empty without flags; a class without an observable
    window scores NaN)."""
    if observable is None:
        return {}
    o = np.asarray(observable, dtype=bool)
    return {"accuracy_observable": class_accuracy(y[o], pred[o]),
            "confusion_observable": confusion(y[o], pred[o]).tolist()}


def evaluate_classical(stats: Mapping[str, np.ndarray], label: np.ndarray, train: np.ndarray,
                       test: np.ndarray, quantile: float = CLASSICAL_QUANTILE,
                       settings: Mapping[str, Any] | None = None,
                       observable: np.ndarray | None = None) -> dict[str, Any]:
    """Fit the thresholds on the training set and score the rule on the test set.

    Returns
    -------
    dict
        ``accuracy`` (per class and ``average``, fractions), ``confusion`` (4x4
        counts, row = true class), with ``observable`` (n_samples,) also
        ``accuracy_observable`` and ``confusion_observable`` on the observable test
        windows, ``quantile``, ``thresholds`` (``torque_Nm``, ``position_step_rad``:
        per joint), ``settings`` (as given, else ``stats["settings"]`` if there).
    """
    h = fit_thresholds(stats, label, train, quantile)
    pred = predict({k: np.asarray(stats[k])[test] for k in STATISTICS}, h)
    y = np.asarray(label)[test]
    return {"accuracy": class_accuracy(y, pred), "confusion": confusion(y, pred).tolist(),
            **observable_scores(y, pred, None if observable is None
                                else np.asarray(observable)[test]),
            "quantile": quantile,
            "thresholds": {"torque_Nm": h["torque"].tolist(),
                           "position_step_rad": h["step"].tolist()},
            "settings": dict(settings if settings is not None else stats.get("settings", {}))}
