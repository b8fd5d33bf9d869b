"""Figures of the diagnosis (paper Figs. 3-7), one colour per observer
(:data:`robofdc.plotstyle.OBSERVER_COLORS`).

* :func:`plot_residuals` -- Figs. 3-5: the faulty joint's position and torque residual,
  the normal run against each fault (``residuals_<OBSERVER>.png``);
* :func:`plot_energies` -- Fig. 6: residual energies per joint and class, median and
  inter-quartile range, log scale (``energies.png``);
* :func:`plot_confusion` -- Fig. 7: one confusion matrix per observer, row-normalised
  (``confusion.png``);
* :func:`plot_quality` -- observer quality per joint (``quality.png``,
  :mod:`robofdc.diagnosis.quality`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robofdc.faults import CLASSES
from robofdc.plotstyle import OBSERVER_COLORS


def plot_residuals(examples: Mapping[str, Any], name: str, path, dt: float) -> None:
    """Figs. 3-5 for observer ``name``: residuals of the figure runs, written to ``path``.

    ``examples`` is :attr:`Dataset.examples <robofdc.diagnosis.dataset.Dataset>`
    (:func:`robofdc.diagnosis.dataset.example_runs`); ``dt`` the tick period, s.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = examples["t"]
    j = examples["joint"]
    color = OBSERVER_COLORS.get(name, "tab:red")
    ex = examples[name]
    fig, axes = plt.subplots(2, 3, figsize=(13, 6), sharex=True)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.09, top=0.9, wspace=0.3, hspace=0.12)
    for c, cls in enumerate(CLASSES[1:]):
        for row, (scale, unit, what) in enumerate(((1e3, "mrad", "position"),
                                                   (1.0, "N m", "torque"))):
            ax = axes[row, c]
            ax.plot(t, scale * ex["normal"][row], color="0.55", lw=0.8, label="normal")
            ax.plot(t, scale * ex[cls][row], color=color, lw=0.8, label=f"{cls} fault")
            ax.axvline(examples["onset_s"], color="k", ls=":", lw=0.8, label="onset")
            ax.set_ylabel(f"{what} residual joint {j} [{unit}]")
            if row == 0:
                ax.set_title(f"{name}: normal vs {cls} fault")
            else:
                ax.set_xlabel("time [s]")
            ax.legend(loc="upper left", fontsize=7)
    fig.suptitle(f"{name} residuals (paper Figs. 3-5), joint {j}")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def plot_energies(features: Mapping[str, np.ndarray], label: np.ndarray, path) -> None:
    """Fig. 6: per observer, position and torque energies per joint and class.

    ``features``: observer -> ndarray of shape (n_samples, 2 n_joints) (rad^2, then
    (N*m)^2);
    ``label``: class index per sample, shape (n_samples,).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(features)
    styles = {0: ("-", "o"), 1: ("--", "s"), 2: (":", "^"), 3: ("-.", "D")}
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.8 * len(names)), squeeze=False)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.06, top=0.94, wspace=0.25, hspace=0.6)
    for i, name in enumerate(names):
        X = features[name]
        n = X.shape[1] // 2
        joints = np.arange(1, n + 1)
        for k, (lo, unit, what) in enumerate(((0, "rad$^2$", "position"),
                                               (n, "(N m)$^2$", "torque"))):
            ax = axes[i, k]
            for c, cls in enumerate(CLASSES):
                m = label == c
                if not m.any():
                    continue
                q = np.quantile(X[m, lo:lo + n].astype(float), [0.25, 0.5, 0.75], axis=0)
                ls, mk = styles[c]
                ax.errorbar(joints, q[1], yerr=[q[1] - q[0], q[2] - q[1]], ls=ls, marker=mk,
                            color=OBSERVER_COLORS.get(name, "k"), ms=4, capsize=2, lw=1,
                            label=cls)
            ax.set_yscale("log")
            ax.set_xticks(joints)
            ax.set_xlabel("joint")
            ax.set_ylabel(f"{what} energy [{unit}]")
            ax.set_title(f"{name}: {what} residual energy (median, IQR)")
            ax.legend(fontsize=7)
    fig.suptitle("Residual energies per class (paper Fig. 6)")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def plot_confusion(results: Mapping[str, Any], path) -> None:
    """Fig. 7: the SVM's confusion matrix of every observer of ``results``
    (:func:`robofdc.diagnosis.evaluation.evaluate`), row-normalised % and counts."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(results)
    fig, axes = plt.subplots(1, len(names), figsize=(3.8 * len(names), 4.0), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.14, top=0.8, wspace=0.35)
    for ax, name in zip(axes[0], names):
        cm = np.asarray(results[name]["confusion"], dtype=float)
        frac = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
        ax.imshow(frac, vmin=0, vmax=1, cmap="Blues")
        for a in range(cm.shape[0]):
            for b in range(cm.shape[1]):
                ax.text(b, a, f"{100 * frac[a, b]:.1f}%\n{int(cm[a, b])}", ha="center",
                        va="center", fontsize=7, color="w" if frac[a, b] > 0.5 else "k")
        short = ["N", "A", "S", "AS"]
        ax.set_xticks(range(4), short)
        ax.set_yticks(range(4), short)
        ax.set_xlabel("predicted class")
        ax.set_ylabel("true class")
        ax.set_title(f"SVM + {name}", color=OBSERVER_COLORS.get(name, "k"))
    fig.suptitle("Confusion matrices, test set (paper Fig. 7); N normal, A actuator, "
                 "S sensor, AS actuator-sensor", fontsize=9)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def plot_quality(quality: Mapping[str, Mapping[str, Any]], path,
                 actuator_Nm: float | None = None) -> None:
    """Observer quality: one panel per key of
    :data:`~robofdc.diagnosis.quality.QUALITY_KEYS`, bars per joint and observer.

    ``quality``: observer -> key -> list of n_joints values (None: not reached, no
    bar); torque, position and estimate errors on a log scale; ``actuator_Nm`` (the
    quality runs' fault, N*m), when given, is drawn on the torque panels.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from robofdc.diagnosis.quality import QUALITY_KEYS
    names = list(quality)
    keys = list(QUALITY_KEYS)
    titles = {"fault_free_torque_rms_Nm": ("fault-free torque residual rms", "N m", True),
              "fault_free_torque_rms_sliding_Nm": ("fault-free torque residual rms, sliding "
                                                   "ticks (every joint moving for 0.3 s)",
                                                   "N m", True),
              "fault_free_position_rms_rad": ("fault-free position residual rms", "rad", True),
              "actuator_estimate_error_rms_Nm": ("actuator: fault-estimate error rms "
                                                 "after settling", "N m", True),
              "actuator_detection_delay_s": ("actuator: torque residual holds half the "
                                             "fault after (no bar: never, or its fault-free "
                                             "rms is half the fault or more)", "s", False),
              "sensor_onset_peak_over_noise": ("sensor: position-residual peak at the onset "
                                               "/ noise std", "-", True)}
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 2.4 * len(keys)), squeeze=False)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.05, top=0.95, hspace=0.55)
    width = 0.8 / max(1, len(names))
    for ax, key in zip(axes[:, 0], keys):
        title, unit, log = titles[key]
        for i, name in enumerate(names):
            v = np.array([np.nan if x is None else x for x in quality[name][key]], dtype=float)
            joints = np.arange(1, v.size + 1)
            ax.bar(joints + (i - (len(names) - 1) / 2) * width, v, width,
                   color=OBSERVER_COLORS.get(name, "0.5"), label=name)
        if actuator_Nm is not None and key.endswith("_Nm"):
            ax.axhline(abs(actuator_Nm), color="k", ls="--", lw=0.8, label="fault")
        if log:
            ax.set_yscale("log")
        else:
            ax.set_ylim(bottom=0.0)
        ax.set_xlim(0.5, len(quality[names[0]][key]) + 0.5)
        ax.set_xticks(np.arange(1, len(quality[names[0]][key]) + 1))
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(f"[{unit}]")
        ax.legend(fontsize=7, ncol=len(names))
    axes[-1, 0].set_xlabel("joint")
    fig.suptitle("Observer quality per joint (quality runs, not in the data set)", fontsize=10)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def write_figures(path_of, data, results: Mapping[str, Any], test: np.ndarray) -> None:
    """Every figure of ``robofdc diagnose``: ``path_of(file name)`` gives where each goes.

    ``residuals_<OBSERVER>.png`` (Figs. 3-5), ``energies.png`` (Fig. 6, test set),
    ``confusion.png`` (Fig. 7), ``quality.png`` (:func:`plot_quality`).
    """
    for name in data.features:
        plot_residuals(data.examples, name, path_of(f"residuals_{name}.png"), data.design.dt)
    plot_energies({k: v[test] for k, v in data.features.items()}, data.label[test],
                  path_of("energies.png"))
    plot_confusion({k: results[k] for k in data.features}, path_of("confusion.png"))
    if data.quality is not None:
        plot_quality(data.quality["observers"], path_of("quality.png"),
                     data.quality["design"].get("actuator_Nm"))
