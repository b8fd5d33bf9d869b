"""Split, training and scoring of the diagnosis, and Table 3 beside the paper's.

:func:`split_indices` splits a data set by run (default: no run on both sides) or at
random (the paper's split); :func:`evaluate` trains the SVM (one-against-one, linear or
Gaussian kernel) and the baselines per observer on the training set and scores them
on the test set; :func:`format_table3` prints the per-class accuracies beside the
paper's Table 3.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import joblib
import numpy as np
from sklearn.exceptions import ConvergenceWarning

from robofdc.classify import class_accuracy, confusion, make_baseline, make_svm
from robofdc.diagnosis.classical import evaluate_classical, observable_scores
from robofdc.diagnosis.detectability import format_detectability
from robofdc.diagnosis.settings import OBSERVERS, SPLITS, DiagnosisSettings, check_kernels
from robofdc.errors import bad
from robofdc.faults import CLASSES
from robofdc.params import check_choice
from robofdc.report import paper as _paper

#: Paper Table 3, per-class accuracy in % (quoted, from :mod:`robofdc.report.paper`).
PAPER_TABLE3: dict[str, dict[str, float]] = {k: dict(v) for k, v in _paper.TABLE3.items()}


def split_indices(label: np.ndarray, run: np.ndarray, run_class: np.ndarray, split: str,
                  test_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Train and test sample indices.

    Parameters
    ----------
    label : ndarray of shape (n_samples,)
        Class index per sample.
    run : ndarray of shape (n_samples,)
        Run (group) per sample.
    run_class : ndarray of shape (n_runs,)
        Fault class of each run.
    split : {"run", "random"}
        ``"run"``: whole runs go to the test set, class of run by class of run, until
        each run class holds ``test_fraction`` of its samples; no run is in both sets.
        ``"random"``: the paper's split, ``test_fraction`` of each class's samples
        drawn at random (overlapping windows of one run fall on both sides).
    test_fraction : float
    seed : int

    Returns
    -------
    train, test : ndarray of int64
        Sorted sample indices.
    """
    split = check_choice("--split", split, SPLITS)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    n = label.shape[0]
    is_test = np.zeros(n, dtype=bool)
    if split == "random":
        for c in np.unique(label):
            idx = np.flatnonzero(label == c)
            k = int(round(test_fraction * idx.size))
            is_test[rng.choice(idx, k, replace=False)] = True
    else:
        per_run = np.bincount(run, minlength=run_class.shape[0])
        test_runs: list[int] = []
        for c in np.unique(run_class):
            runs = np.flatnonzero((run_class == c) & (per_run > 0))
            if runs.size < 2:
                raise bad("--samples", "enough samples for at least two runs per class "
                          "(split by run)", int(n))
            runs = rng.permutation(runs)
            cum = np.cumsum(per_run[runs])
            target = test_fraction * cum[-1]
            k = int(np.searchsorted(cum, target))  # first prefix reaching the target
            if k > 0 and abs(cum[k - 1] - target) <= abs(cum[k] - target):
                k -= 1
            k = min(max(k + 1, 1), runs.size - 1)
            test_runs.extend(runs[:k].tolist())
        is_test = np.isin(run, np.asarray(test_runs))
    return np.flatnonzero(~is_test), np.flatnonzero(is_test)



def stratified_subset(y: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """About ``n`` sample indices with the classes equally represented.

    Each class gives ``n // n_classes`` samples (all of its samples if it has fewer),
    drawn at random without replacement.

    Parameters
    ----------
    y : ndarray of shape (n_samples,)
        Class per sample.
    n : int
        Wanted size; ``n <= 0`` or ``n >= y.size`` gives every index.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of int
        Sorted indices into ``y``.
    """
    if n <= 0 or n >= y.size:
        return np.arange(y.size)
    classes = np.unique(y)
    idx = [rng.choice(np.flatnonzero(y == c), min(int(np.sum(y == c)), n // classes.size),
                      replace=False) for c in classes]
    return np.sort(np.concatenate(idx))


def evaluate(features: Mapping[str, np.ndarray], label: np.ndarray, train: np.ndarray,
             test: np.ndarray, settings: DiagnosisSettings, kernel: str | Sequence[str],
             seed: int, progress: Callable[[str], None] | None = None,
             fitted: dict | None = None, observable: np.ndarray | None = None,
             fault_joint: np.ndarray | None = None) -> dict[str, Any]:
    """Train the SVM(s) (and the baselines) per observer and score them on the test set.

    ``kernel`` is one kernel or several (each gets its own SVM); the first is the
    headline. ``fitted``, when given, receives each observer's trained SVM pipeline of
    the first kernel by name. ``observable`` (n_samples,), bool, when given, adds the
    scores on the observable test windows (``accuracy_observable``,
    ``confusion_observable``; the classifiers are trained on every training window).
    ``fault_joint`` (n_samples,), when given, adds ``recall_by_joint``: per fault class,
    the share of its test windows recognised as that class, per faulty joint (NaN where
    a joint has none).

    Returns
    -------
    dict
        ``{observer: {"accuracy": {class: fraction, "average": fraction},
        "confusion": [[count]], "svm_fit_s": s, "svm_fit_cpu_s": s, "svm_predict_s": s,
        "svm_converged": bool, ["accuracy_observable", "confusion_observable",]
        "kernels": {kernel: {the same keys}},
        "baselines": {name: {"accuracy": ..., "confusion": ..., "train_samples": n,
        "fit_s": s, "predict_s": s}}}}``; the top-level SVM keys are the first
        kernel's. CPU times are the process's (every thread), beside wall times.
    """
    kernels = check_kernels("--kernel", kernel, settings.loss)
    say = progress or (lambda msg: None)
    y_tr, y_te = label[train], label[test]
    sub = stratified_subset(y_tr, settings.baseline_train_samples,
                            np.random.default_rng(np.random.SeedSequence([seed, 7])))
    sub_te = stratified_subset(y_te, settings.baseline_test_samples,
                               np.random.default_rng(np.random.SeedSequence([seed, 9])))
    out: dict[str, Any] = {}
    for name, X in features.items():
        X_tr, X_te = X[train].astype(float), X[test].astype(float)
        per_kernel: dict[str, Any] = {}
        for k in kernels:
            # the six binary machines of the linear SVM on every core, in threads
            # (liblinear releases the GIL; no copy of the data set per process): the
            # same machines as one after another (each has its own seeded problem)
            model = make_svm(k, C=settings.C, loss=settings.loss,
                             n_components=settings.rbf_components,
                             gamma=settings.rbf_gamma or None, seed=seed, n_jobs=-1)
            t, cpu = time.perf_counter(), time.process_time()
            with warnings.catch_warnings(record=True) as caught, \
                    joblib.parallel_config(backend="threading"):
                warnings.simplefilter("always", ConvergenceWarning)
                model.fit(X_tr, y_tr)
            fit_s, fit_cpu = time.perf_counter() - t, time.process_time() - cpu
            if fitted is not None and k == kernels[0]:
                fitted[name] = model
            t = time.perf_counter()
            pred = model.predict(X_te)
            per_kernel[k] = {
                "accuracy": class_accuracy(y_te, pred),
                "confusion": confusion(y_te, pred).tolist(),
                **observable_scores(y_te, pred, None if observable is None
                                    else observable[test]),
                **({} if fault_joint is None else
                   {"recall_by_joint": recall_by_joint(y_te, pred, fault_joint[test])}),
                "svm_fit_s": fit_s, "svm_fit_cpu_s": fit_cpu,
                "svm_predict_s": time.perf_counter() - t,
                "svm_converged": not any(issubclass(w.category, ConvergenceWarning)
                                         for w in caught),
            }
            say(f"{name}: SVM ({k}) average accuracy "
                f"{per_kernel[k]['accuracy']['average']:.4f} (fit {fit_s:.1f} s)")
        entry: dict[str, Any] = {**per_kernel[kernels[0]], "kernels": per_kernel,
                                 "baselines": {}}
        for b in settings.baselines:
            # k-NN prediction (a neighbour search per test sample) dominated paper-scale
            # classification on one core; its threads give the same neighbours
            est = make_baseline(b, seed=seed, knn_neighbors=settings.knn_neighbors,
                                n_jobs=-1 if b == "knn" else None)
            t = time.perf_counter()
            est.fit(X_tr[sub], y_tr[sub])
            b_fit = time.perf_counter() - t
            t = time.perf_counter()
            bp = est.predict(X_te[sub_te])
            entry["baselines"][b] = {"accuracy": class_accuracy(y_te[sub_te], bp),
                                     "confusion": confusion(y_te[sub_te], bp).tolist(),
                                     "train_samples": int(sub.size),
                                     "test_samples": int(sub_te.size), "fit_s": b_fit,
                                     "predict_s": time.perf_counter() - t}
        out[name] = entry
    return out


def recall_by_joint(y: np.ndarray, pred: np.ndarray, joint: np.ndarray
                    ) -> dict[str, list[float]]:
    """Per fault class, the recall of its windows by faulty joint (joints 1..max).

    Parameters
    ----------
    y, pred : ndarray of shape (n_samples,)
        True and predicted classes.
    joint : ndarray of shape (n_samples,)
        Faulty joint of each window (0 for normal windows).

    Returns
    -------
    dict of str -> list of float
        ``{class: [recall of joint 1, ..., joint n]}`` for the fault classes; NaN where
        a joint has no window of the class.
    """
    n = int(np.max(joint)) if joint.size else 0
    out = {}
    for i, c in enumerate(CLASSES[1:], start=1):
        out[c] = [float(np.mean(pred[(y == i) & (joint == j)] == i))
                  if np.any((y == i) & (joint == j)) else float("nan")
                  for j in range(1, n + 1)]
    return out


def coverage(label: np.ndarray, observable: np.ndarray, idx: np.ndarray | None = None
             ) -> dict[str, Any]:
    """The observable share of fault windows: ``coverage`` (every fault class together),
    ``per_class`` (class -> share) and the same on the samples ``idx`` (the test set) as
    ``test`` and ``test_per_class``."""
    def share(sel):
        fault = sel & (label > 0)
        out = {"all": float(observable[fault].mean()) if fault.any() else float("nan")}
        for i, c in enumerate(CLASSES[1:], start=1):
            m = sel & (label == i)
            out[c] = float(observable[m].mean()) if m.any() else float("nan")
        return out

    every = share(np.ones(label.shape, dtype=bool))
    out = {"coverage": every.pop("all"), "per_class": every}
    if idx is not None:
        sel = np.zeros(label.shape, dtype=bool)
        sel[idx] = True
        test = share(sel)
        out.update({"test": test.pop("all"), "test_per_class": test})
    return out


#: Least training samples per leaf of the time-only tree (:func:`time_only_accuracy`):
#: a tenth of a second of one run's windows at the 1 ms hop, so that a leaf is a time
#: interval shared by runs, not one run's windows.
TIME_ONLY_MIN_LEAF = 100


def time_only_accuracy(start_s: np.ndarray, label: np.ndarray, train: np.ndarray,
                       test: np.ndarray) -> float:
    """The confound: average test accuracy of a classifier that sees only the window's
    start time (a CART tree, ``min_samples_leaf`` :data:`TIME_ONLY_MIN_LEAF`).

    Near 0.25 (chance) when the start time says nothing about the class; the higher
    it is, the more a classifier on features that encode time (a fixed reference's
    phase) could score without diagnosing anything.

    Parameters
    ----------
    start_s : ndarray of shape (n_samples,)
        Window start, s.
    label : ndarray of shape (n_samples,)
    train, test : ndarray of int
        Sample indices of the split.

    Returns
    -------
    float
        Mean of the four class recalls on the test set (as Table 3's ``average``).
    """
    from sklearn.tree import DecisionTreeClassifier
    x = np.asarray(start_s, dtype=float)[:, None]
    tree = DecisionTreeClassifier(min_samples_leaf=TIME_ONLY_MIN_LEAF, random_state=0)
    tree.fit(x[train], label[train])
    return float(class_accuracy(label[test], tree.predict(x[test]))["average"])


def beside_svm(data, train: np.ndarray, test: np.ndarray) -> dict[str, Any]:
    """What ``metrics.json`` puts beside the SVMs, on the same split: ``classical``
    (:func:`robofdc.diagnosis.classical.evaluate_classical` on ``data.classical``) and
    ``confound`` (``time_only_accuracy``, :func:`time_only_accuracy`;
    ``time_only_min_leaf``)."""
    out: dict[str, Any] = {}
    if data.classical is not None:
        out["classical"] = evaluate_classical(data.classical, data.label, train, test,
                                              observable=data.observable)
    if data.observable is not None:
        out["observable"] = coverage(data.label, data.observable, test)
    out["confound"] = {"time_only_accuracy": time_only_accuracy(
        data.start * data.design.dt, data.label, train, test),
        "time_only_min_leaf": TIME_ONLY_MIN_LEAF}
    return out


# --- reporting ------------------------------------------------------------------------

def score_saved_dataset(path: str | Path, settings: DiagnosisSettings, split: str,
                        kernel: str | Sequence[str], seed: int) -> dict[str, Any]:
    """Split a saved ``dataset.parquet`` anew and score it (:func:`evaluate`).

    The class of each run is the largest label among its samples (a fault run's
    samples are normal before the onset).

    Returns
    -------
    dict
        ``split``, ``kernel`` (the first), ``kernels``, ``train_samples``,
        ``test_samples``, ``runs_in_both`` and ``observers`` (as :func:`evaluate`).
    """
    from robofdc.diagnosis.dataset import read_dataset
    feats, label, run = read_dataset(path)
    run_class = np.zeros(int(run.max()) + 1, dtype=np.int8)
    np.maximum.at(run_class, run, label)
    train, test = split_indices(label, run, run_class, split, settings.test_fraction, seed)
    kernels = check_kernels("--kernel", kernel, settings.loss)
    res = evaluate(feats, label, train, test, settings, kernels, seed)
    return {"split": split, "kernel": kernels[0], "kernels": list(kernels),
            "train_samples": int(train.size),
            "test_samples": int(test.size),
            "runs_in_both": int(np.intersect1d(np.unique(run[train]),
                                               np.unique(run[test])).size),
            "observers": res}


def split_summary(data, train: np.ndarray, test: np.ndarray,
                  settings: DiagnosisSettings) -> dict[str, Any]:
    """The ``dataset`` block of the metrics: runs and samples on each side of a split.

    Parameters
    ----------
    data : Dataset
    train, test : ndarray of int
        Sample indices (:func:`split_indices`).
    settings : DiagnosisSettings

    Returns
    -------
    dict
        Runs (in all, per class, train / test, ``runs_in_both``), samples (train / test,
        per class), window and hop (ticks), tick period and run durations (s), labels.
    """
    def counts(idx):
        return {c: int(np.sum(data.label[idx] == i)) for i, c in enumerate(CLASSES)}

    design = data.design
    train_runs = np.unique(data.run[train])
    test_runs = np.unique(data.run[test])
    return {
        "runs": len(design.specs),
        "runs_per_class": np.bincount(design.run_class, minlength=4).tolist(),
        "train_runs": int(train_runs.size), "test_runs": int(test_runs.size),
        "runs_in_both": int(np.intersect1d(train_runs, test_runs).size),
        "train_samples": int(train.size), "test_samples": int(test.size),
        "train_per_class": counts(train), "test_per_class": counts(test),
        "window_ticks": design.window, "hop_ticks": design.hop,
        "dt_s": design.dt, "run_duration_s": design.n_steps * design.dt,
        "mean_run_duration_s": float(design.run_steps.mean()) * design.dt,
        "labels": settings.labels,
        "min_fault_ticks": settings.fault_ticks(1.0 / design.dt),
    }


def with_momentum_features(features: Mapping[str, np.ndarray], classical: Mapping[str, Any]
                           ) -> dict[str, np.ndarray]:
    """Every observer's energies plus the classical window statistics, as extra columns.

    ``<OBSERVER>+momentum`` holds the observer's ``2 n`` energies followed by the
    ``n`` persistent-torque statistics ``T_j`` (N*m) and the ``n`` position steps ``S_j``
    (rad) of :mod:`robofdc.diagnosis.classical` (non-negative, so the SVM's ``log10``
    applies to them as to the energies). The statistics come from the momentum residual
    and the measurement, not from the observer: they add the one-tick step that an
    energy over a whole window dilutes, and a torque level over the window's end.
    """
    extra = np.concatenate([np.asarray(classical["torque"], dtype=np.float32),
                            np.asarray(classical["step"], dtype=np.float32)], axis=1)
    return {**features, **{f"{name}+momentum": np.concatenate([x, extra], axis=1)
                           for name, x in features.items()}}


def format_table3(metrics: Mapping[str, Any]) -> str:
    """Paper Table 3 beside ours (SVM per observer, per-class accuracy, %), then the
    classical baseline's row and the time-only confound when the metrics have them.

    With several kernels (``metrics["kernels"]``) each class has one row per kernel,
    each beside the paper's value.
    """
    obs = metrics["observers"]
    cols = [n for n in OBSERVERS if n in obs] + [n for n in obs if n not in OBSERVERS]
    kernels = list(metrics.get("kernels") or [metrics["kernel"]])
    several = len(kernels) > 1
    rows = list(CLASSES) + ["average"]
    # a paper column beside each column ("-" where the paper has none); widths fit names
    paper = {n: True for n in cols}
    wp = {n: max(14, len(n) + 7) for n in cols}
    wo = {n: max(13, len(n) + 6) for n in cols}
    head = (f"{'class':<16}" + (f"{'kernel':<8}" if several else "")
            + "".join((f"{n + ' paper':>{wp[n]}}" if paper[n] else "")
                      + f"{n + ' ours':>{wo[n]}}" for n in cols))
    lines = [f"Table 3: SVM ({', '.join(kernels)}) per-class accuracy, % "
             f"(split by {metrics['split']}, {metrics['samples']} samples, "
             f"{metrics['dataset']['test_samples']} test)", head]
    keys = ["accuracy"]
    cov = metrics.get("observable")
    if cov and all("accuracy_observable" in obs[n] for n in cols):
        keys.append("accuracy_observable")
    for key in keys:
        if key == "accuracy_observable":
            lines += ["", f"On observable windows (coverage {100 * cov['coverage']:.1f} % of "
                      f"fault windows, test {100 * cov['test']:.1f} %; the paper's values "
                      "repeated)", head]
        for r in rows:
            for k in kernels:
                cells = []
                for n in cols:
                    p = PAPER_TABLE3.get(n, {}).get(r)
                    acc = obs[n]["kernels"][k][key] if several else obs[n][key]
                    if paper[n]:
                        cells.append(f"{'-' if p is None else f'{p:.1f}':>{wp[n]}}")
                    cells.append(f"{100 * acc[r]:>{wo[n]}.1f}")
                lead = f"{r:<16}" + (f"{k:<8}" if several else "")
                lines.append(lead + "".join(cells))
    beside = _beside_lines(metrics)
    if metrics.get("detectability"):
        beside += ["", format_detectability(metrics["detectability"])]
    return "\n".join(lines + ([""] + beside if beside else []))


def _beside_lines(metrics: Mapping[str, Any]) -> list[str]:
    """Table 3's classical row (per class, %) and the time-only confound."""
    out = []
    cl = metrics.get("classical")
    if cl:
        acc = cl["accuracy"]
        out.append("classical (momentum residual + thresholds, no SVM): "
                   + ", ".join(f"{r} {100 * acc[r]:.1f}" for r in list(CLASSES) + ["average"]))
        if "accuracy_observable" in cl:
            acc = cl["accuracy_observable"]
            out.append("classical on observable windows: " + ", ".join(
                f"{r} {100 * acc[r]:.1f}" for r in list(CLASSES) + ["average"]))
    conf = metrics.get("confound")
    if conf:
        out.append(f"confound: start time alone, average {100 * conf['time_only_accuracy']:.1f}"
                   " (chance 25.0)")
    return out
