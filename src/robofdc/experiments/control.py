"""``robofdc control``: the fault-tolerant control experiment (paper Sec. 4.3, Figs. 8-11)
and its outputs.

The runs and their metrics are :func:`robofdc.control.experiment.control_experiment`'s
(the metrics are defined there); this module writes them, ``control_metrics.json``,
``control_run.json`` and Figs. 8-11, atomically (:func:`run_control_experiment` with
``out_dir``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from robofdc.control.experiment import (FAULTS, chattering_index, control_experiment,
                                        parse_faults, reads_observer, reference_record,
                                        train_network_for)
from robofdc.control.gains import ControlSettings
from robofdc.control.registry import CONTROLLERS
from robofdc.io import atomic_outputs
from robofdc.plotstyle import CONTROLLER_COLORS
from robofdc.provenance import provenance
from robofdc.scenario import Scenario

__all__ = ["CONFIG_SECTIONS", "FAULTS", "FIGURE_CONTROLLERS", "chattering_index",
           "parse_faults", "plot_difference", "plot_tracking", "reads_observer",
           "reference_record", "run_control_experiment", "train_network_for",
           "write_outputs"]

#: Configuration sections this experiment adds (``[control]``).
CONFIG_SECTIONS = {"control": ControlSettings}

#: The controllers of Figs. 8-11.
FIGURE_CONTROLLERS = ("AMFBVSC", "FBVSC", "BVSC")


def run_control_experiment(scenario: Scenario, settings: ControlSettings | None = None, *,
                           controllers: Sequence[str] = tuple(CONTROLLERS),
                           faults: Sequence[str] = FAULTS, duration: float | None = None,
                           seed: int | None = None, out_dir: str | Path | None = None,
                           progress: Callable[[str, int], None] | None = None,
                           network=None, observer_gains=None, transient_s: float = 0.5,
                           chatter_cutoff_hz: float = 50.0, keep_runs: bool = False) -> dict:
    """Run every controller under normal and faulty conditions, measure them and, with
    ``out_dir``, write the outputs.

    Parameters
    ----------
    scenario, settings, controllers, faults, duration, seed, progress, network,
    observer_gains, transient_s, chatter_cutoff_hz, keep_runs
        As :func:`robofdc.control.experiment.control_experiment`.
    out_dir : path, optional
        If given, writes ``control_metrics.json``, ``control_run.json`` and the figures
        there, atomically (:func:`write_outputs`).

    Returns
    -------
    dict
        ``{"metrics": controller -> condition -> metric -> list per joint (or scalar),
        "meta": {...}}`` (plus ``"runs"`` with ``keep_runs``).
    """
    out = control_experiment(scenario, settings, controllers=controllers, faults=faults,
                             duration=duration, seed=seed, progress=progress,
                             network=network, observer_gains=observer_gains,
                             transient_s=transient_s, chatter_cutoff_hz=chatter_cutoff_hz,
                             keep_runs=keep_runs or out_dir is not None)
    if out_dir is not None:
        write_outputs(out, out["runs"], Path(out_dir))
        if not keep_runs:
            del out["runs"]
    return out


def write_outputs(result: dict, runs: dict, out_dir: Path) -> list[Path]:
    """Write ``control_metrics.json``, ``control_run.json`` (the run's ``meta`` and its
    :func:`~robofdc.provenance.provenance`) and the figures into ``out_dir``, atomically."""
    meta = result["meta"]
    paths = []
    with atomic_outputs() as outs:
        final = out_dir / "control_metrics.json"
        doc = dict(result["metrics"])
        outs.path(final).write_text(json.dumps(doc, indent=2, sort_keys=False))
        paths.append(final)
        final = out_dir / "control_run.json"
        outs.path(final).write_text(json.dumps({**meta, "provenance": provenance()}, indent=2))
        paths.append(final)
        shown = [c for c in FIGURE_CONTROLLERS if c in runs] or list(runs)
        final = out_dir / "fig08_position_tracking.png"
        plot_tracking(runs, shown, meta, outs.path(final))
        paths.append(final)
        conds = meta["conditions"]
        for number, cond in zip((9, 10, 11), FAULTS):
            if cond in conds:
                final = out_dir / f"fig{number:02d}_{cond}_position_difference.png"
                plot_difference(runs, shown, meta, cond, outs.path(final))
                paths.append(final)
    return paths


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_tracking(runs: dict, shown: Sequence[str], meta: dict, path: Path) -> None:
    """Fig. 8: faulty-joint position and tracking error of each controller per fault."""
    plt = _plt()
    conds = [c for c in meta["conditions"] if c != "normal"] or ["normal"]
    j = meta["fault_joints"][0] - 1
    fig, axes = plt.subplots(len(conds), 2, figsize=(12, 2.8 * len(conds)), squeeze=False,
                             sharex=True, constrained_layout=True)
    for row, cond in enumerate(conds):
        i = meta["conditions"].index(cond)
        ax_q, ax_e = axes[row]
        first = runs[shown[0]][0]
        ax_q.plot(first.t, np.rad2deg(first.q_ref[i, :, j]), color="k", lw=1.0, ls=":",
                  label="reference")
        for name in shown:
            r, colour = runs[name][0], CONTROLLER_COLORS[name]
            ax_q.plot(r.t, np.rad2deg(r.q[i, :, j]), color=colour, lw=1.0, label=name)
            ax_e.plot(r.t, 1e3 * (r.q[i, :, j] - r.q_ref[i, :, j]), color=colour, lw=0.8,
                      label=name)
        for ax in (ax_q, ax_e):
            ax.axvline(meta["onset_s"], color="r", lw=0.8, ls="--")
        ax_q.set_ylabel(f"q{j + 1} (true) [deg]")
        ax_e.set_ylabel(f"q{j + 1} - q{j + 1},ref [mrad]")
        ax_q.set_title(f"{cond} fault on joint {j + 1} (onset {meta['onset_s']:g} s, red)")
        ax_e.set_title("tracking error")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[0, 1].legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Fault-tolerant control, {meta.get('robot', 'PUMA 560')} (paper Fig. 8)")
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def plot_difference(runs: dict, shown: Sequence[str], meta: dict, cond: str, path: Path) -> None:
    """Figs. 9-11: true-position difference faulty - normal on the faulty joint, mrad."""
    plt = _plt()
    i = meta["conditions"].index(cond)
    j = meta["fault_joints"][0] - 1
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    for name in shown:
        r, nrm = runs[name]
        ax.plot(r.t, 1e3 * (r.q[i, :, j] - nrm.q[i, :, j]), color=CONTROLLER_COLORS[name],
                lw=1.0, label=name)
    ax.axvline(meta["onset_s"], color="r", lw=0.8, ls="--", label="fault onset")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"q{j + 1},faulty - q{j + 1},normal [mrad]")
    ax.set_title(f"{cond} fault on joint {j + 1}: true-position difference (paper Figs. 9-11)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
