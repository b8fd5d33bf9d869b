"""Fault-diagnosis costs: SVM training at paper scale and the whole ``robofdc diagnose``.

* ``svm_train_s_1p5M``: one-against-one linear SVM (log + scaling + 6 liblinear
  machines) on 1,500,000 x 12 log-normal energies with overlapping classes (the hard
  case for the solver: separable data converges faster). ``svm_rbf_train_s_200k``: the
  Nystroem Gaussian SVM on 200,000 samples (it scales linearly in the samples).
* ``diagnose_paper_s`` / ``diagnose_peak_rss_mib``: ``robofdc diagnose --samples
  2000000`` (split by run, linear kernel) in a child process; wall time and the child's
  peak resident memory (``getrusage(RUSAGE_CHILDREN).ru_maxrss``). ``--quick`` runs the
  default 40,000 samples instead (keys ``diagnose_quick_s``, ``diagnose_quick_peak_rss_mib``).
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _energies(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(4), n // 4)
    centers = 0.3 * rng.normal(size=(4, 12))
    return np.exp(centers[y] + rng.normal(size=(y.size, 12))), y


def svm_train_seconds(n: int, kernel: str = "linear") -> float:
    import warnings

    from robofdc.classify import make_svm
    X, y = _energies(n, 0)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        make_svm(kernel, seed=0).fit(X, y)
    return time.perf_counter() - t0


def diagnose_child(samples: int) -> tuple[float, float, dict]:
    """Run ``robofdc diagnose`` in a child; wall s, child peak RSS MiB, metrics."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        code = ("import sys; from robofdc.cli import main; "
                f"sys.exit(main(['diagnose', '--samples', '{samples}', '--out', r'{out}']))")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        wall = time.perf_counter() - t0
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # KiB -> MiB
        metrics = json.loads((out / "metrics.json").read_text())
    return wall, rss, metrics


def run(report: dict, quick: bool = False) -> dict:
    n = 200_000 if quick else 1_500_000
    key = "svm_train_s_200k" if quick else "svm_train_s_1p5M"
    report[key] = svm_train_seconds(n)
    print(f"  linear OvO SVM on {n} samples: {report[key]:.1f} s")
    report["svm_rbf_train_s_200k"] = svm_train_seconds(200_000, "rbf")
    print(f"  Nystroem Gaussian OvO SVM on 200000 samples: {report['svm_rbf_train_s_200k']:.1f} s")
    samples = 40_000 if quick else 2_000_000
    wall, rss, m = diagnose_child(samples)
    tag = "quick" if quick else "paper"
    report[f"diagnose_{tag}_s"] = wall
    report[f"diagnose_{'quick_' if quick else ''}peak_rss_mib"] = rss
    report[f"diagnose_{tag}_average_accuracy"] = {k: v["accuracy"]["average"]
                                                  for k, v in m["observers"].items()}
    report[f"diagnose_{tag}_timings_s"] = m["timings_s"]
    print(f"  robofdc diagnose --samples {samples}: {wall:.1f} s, peak RSS {rss:.0f} MiB")
    return report
