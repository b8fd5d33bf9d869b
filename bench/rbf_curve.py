"""Study: the Gaussian-kernel SVM's accuracy against its number of components, and
against libsvm's exact SVC on subsets.

Not a timing benchmark (not in ``bench/run.py``'s suites; ``bench_rbf`` times the
chosen setting): it measures what ``[diagnosis] rbf_components`` and ``rbf_gamma`` /
``C`` should be, on a saved ``dataset.parquet``, without looking at its test set. The
data set is split by run as ``robofdc diagnose`` splits it (``--seed``, test fraction
0.25); the **training** runs are split again by run (``--val-fraction``, another seed)
into a fitting part and a validation part, and every number printed is an average
per-class accuracy on the validation part.

* ``--components 25,50,100,200,400``: :class:`robofdc.classify.NystroemSVC` on the
  whole fitting part, one row per number of components (fit wall and CPU seconds,
  Newton steps, the load average at the start);
* ``--exact 5000,20000,50000``: libsvm's exact ``SVC(kernel="rbf")`` on stratified
  subsets of the fitting part (its learning curve), beside NystroemSVC on the same
  subset and the share of equal predictions on ``--exact-val`` validation samples;
* ``--exact-l2 10000``: the same against the exact L2 soft-margin machine (NystroemSVC's
  objective with the exact kernel): libsvm on the kernel ``K + I / (2C)`` with no bound
  on the multipliers (the L2-SVM dual, Cortes & Vapnik 1995), which isolates the error
  of the low-rank map from the difference between the slack losses;
* ``--gamma 0.02,0.083,0.3 --C 0.1,1,10``: a grid on a ``--grid-samples`` stratified
  subset of the fitting part, at ``--grid-components``.

Usage::

    python bench/rbf_curve.py DATASET.parquet [--observers NHVSO,ANHVSO]
        [--components 25,50,100,200,400] [--exact 5000,20000,50000]
        [--gamma ... --C ...]

Prints Markdown tables (the ones in ``docs/diagnosis.md``).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import warnings

import numpy as np


def _split(path: str, seed: int, val_fraction: float):
    """Features, labels and (fit, validation) indices inside the training runs."""
    from robofdc.diagnosis import read_dataset, split_indices
    feats, label, run = read_dataset(path)
    run_class = np.zeros(int(run.max()) + 1, dtype=np.int8)
    np.maximum.at(run_class, run, label)
    train, _test = split_indices(label, run, run_class, "run", 0.25, seed)
    fit, val = split_indices(label[train], run[train], run_class, "run", val_fraction,
                             seed + 1000)
    return feats, label, train[fit], train[val]


def _fit(model, X, y) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(X, y)
    return time.perf_counter() - t, time.process_time() - c


def _avg(y, p) -> float:
    from robofdc.classify import class_accuracy
    return 100.0 * class_accuracy(y, p)["average"]


def exact_l2_predict(X, y, Xq, gamma: float, C: float) -> np.ndarray:
    """One-against-one exact L2 soft-margin Gaussian SVM (bias free, unpenalised):
    per pair, libsvm's SVC on the precomputed kernel ``K + I / (2C)`` with a bound on
    the multipliers so large that none reaches it (checked)."""
    from sklearn.svm import SVC

    from robofdc.gaussian_svm import _gauss_kernel, _ovo_votes
    classes = np.unique(y)
    pairs = np.array([(i, j) for i in range(classes.size) for j in range(i + 1, classes.size)])
    dec = np.empty((Xq.shape[0], pairs.shape[0]))
    bound = 1e6
    for k, (i, j) in enumerate(pairs):
        idx = np.flatnonzero((y == classes[i]) | (y == classes[j]))
        K = _gauss_kernel(X[idx], X[idx], gamma)
        K[np.diag_indices_from(K)] += 1.0 / (2.0 * C)
        svc = SVC(kernel="precomputed", C=bound, tol=1e-4, cache_size=1000)
        svc.fit(K, np.where(y[idx] == classes[j], 1, -1))
        if np.abs(svc.dual_coef_).max() >= 0.1 * bound:
            raise RuntimeError("exact L2 SVM: a multiplier reached the bound; raise it")
        dec[:, k] = svc.decision_function(_gauss_kernel(Xq, X[idx], gamma))
    return classes[np.argmax(_ovo_votes(dec, pairs, classes.size), axis=1)]


def main(argv=None) -> int:
    from robofdc.classify import make_exact_svm, make_svm
    from robofdc.diagnosis import stratified_subset
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--observers", default="VSO,HVSO,NHVSO,ANHVSO")
    ap.add_argument("--seed", type=int, default=0, help="split seed (as robofdc diagnose)")
    ap.add_argument("--val-fraction", type=float, default=0.25)
    ap.add_argument("--components", default="25,50,100,200,400")
    ap.add_argument("--exact", default="", help="exact-SVC subset sizes, e.g. 5000,20000")
    ap.add_argument("--exact-val", type=int, default=20000)
    ap.add_argument("--exact-l2", default="", help="exact-L2-SVM subset sizes, e.g. 10000")
    ap.add_argument("--exact-components", type=int, default=200)
    ap.add_argument("--gamma", default="", help="grid of gamma values")
    ap.add_argument("--C", default="1", help="grid of C values (with --gamma)")
    ap.add_argument("--grid-samples", type=int, default=200000)
    ap.add_argument("--grid-components", type=int, default=200)
    args = ap.parse_args(argv)
    feats, label, fit, val = _split(args.dataset, args.seed, args.val_fraction)
    names = [n for n in args.observers.split(",") if n]
    rng = np.random.default_rng(12345)
    print(f"fit {fit.size} / validation {val.size} samples (training runs only); "
          f"load {os.getloadavg()[0]:.1f}")
    y_fit, y_val = label[fit], label[val]
    if args.components:
        comps = [int(c) for c in args.components.split(",")]
        print("\n| observer | linear | " + " | ".join(f"rbf {c}" for c in comps) + " |")
        print("|---" * (2 + len(comps)) + "|")
        timing = []
        for n in names:
            X_fit, X_val = feats[n][fit].astype(float), feats[n][val].astype(float)
            m = make_svm("linear")
            _fit(m, X_fit, y_fit)
            cells = [f"{_avg(y_val, m.predict(X_val)):.1f}"]
            for c in comps:
                load = os.getloadavg()[0]
                m = make_svm("rbf", n_components=c)
                w, cpu = _fit(m, X_fit, y_fit)
                cells.append(f"{_avg(y_val, m.predict(X_val)):.1f}")
                timing.append((n, c, w, cpu, load, int(m[-1].n_iter_.max()), m[-1].rank_))
            print(f"| {n} | " + " | ".join(cells) + " |")
        print("\n| observer | components | rank | fit wall s | fit CPU s | load | "
              "Newton steps (max) |\n|---|---|---|---|---|---|---|")
        for n, c, w, cpu, load, it, rank in timing:
            print(f"| {n} | {c} | {rank} | {w:.1f} | {cpu:.1f} | {load:.1f} | {it} |")
    if args.exact:
        sizes = [int(s) for s in args.exact.split(",")]
        q = stratified_subset(y_val, args.exact_val, rng)
        print(f"\nexact SVC(rbf) vs NystroemSVC({args.exact_components}) on stratified "
              f"subsets, scored on {q.size} validation samples\n")
        print("| observer | train samples | exact % | exact fit s | NystroemSVC % | "
              "equal predictions % |\n|---|---|---|---|---|---|")
        for n in names:
            X_q = feats[n][val][q].astype(float)
            for s in sizes:
                sub = stratified_subset(y_fit, s, rng)
                X_s = feats[n][fit][sub].astype(float)
                ex = make_exact_svm("rbf")
                w, _ = _fit(ex, X_s, y_fit[sub])
                pe = ex.predict(X_q)
                ap_ = make_svm("rbf", n_components=args.exact_components)
                _fit(ap_, X_s, y_fit[sub])
                pa = ap_.predict(X_q)
                print(f"| {n} | {sub.size} | {_avg(y_val[q], pe):.1f} | {w:.0f} | "
                      f"{_avg(y_val[q], pa):.1f} | {100 * np.mean(pe == pa):.1f} |")
    if args.exact_l2:
        sizes = [int(s) for s in args.exact_l2.split(",")]
        q = stratified_subset(y_val, args.exact_val, rng)
        print(f"\nexact L2 soft-margin SVM vs NystroemSVC({args.exact_components}), the same "
              f"objective, scored on {q.size} validation samples\n")
        print("| observer | train samples | exact L2 % | NystroemSVC % | "
              "equal predictions % |\n|---|---|---|---|---|")
        for n in names:
            X_q = feats[n][val][q].astype(float)
            for s in sizes:
                sub = stratified_subset(y_fit, s, rng)
                X_s = feats[n][fit][sub].astype(float)
                ap_ = make_svm("rbf", n_components=args.exact_components)
                _fit(ap_, X_s, y_fit[sub])
                pa = ap_.predict(X_q)
                pre = ap_[:-1]
                pe = exact_l2_predict(pre.transform(X_s), y_fit[sub], pre.transform(X_q),
                                      ap_[-1].gamma_, ap_[-1].C)
                print(f"| {n} | {sub.size} | {_avg(y_val[q], pe):.1f} | "
                      f"{_avg(y_val[q], pa):.1f} | {100 * np.mean(pe == pa):.1f} |")
    if args.gamma:
        gammas = [float(g) for g in args.gamma.split(",")]
        Cs = [float(c) for c in args.C.split(",")]
        sub = stratified_subset(y_fit, args.grid_samples, rng)
        print(f"\ngrid on {sub.size} fitting samples, {args.grid_components} components\n")
        print("| observer | gamma | " + " | ".join(f"C = {c:g}" for c in Cs) + " |")
        print("|---" * (2 + len(Cs)) + "|")
        for n in names:
            X_s, X_val = feats[n][fit][sub].astype(float), feats[n][val].astype(float)
            for g in gammas:
                cells = []
                for c in Cs:
                    m = make_svm("rbf", n_components=args.grid_components, gamma=g, C=c)
                    _fit(m, X_s, y_fit[sub])
                    cells.append(f"{_avg(y_val, m.predict(X_val)):.1f}")
                print(f"| {n} | {g:g} | " + " | ".join(cells) + " |")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"\npeak RSS {rss:.0f} MiB; load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
