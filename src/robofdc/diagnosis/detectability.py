"""Detectability: what each observer's trained diagnosis recognises, per joint and fault size.

The SVM of an observer is trained on the data set of :func:`~robofdc.diagnosis.dataset.
generate_dataset`, whose actuator faults all have the scenario's one size (``[fault]
actuator_Nm``, random sign). Table 3 therefore says how well the class is recognised at
that size only. Here the trained diagnosis is shown actuator faults of other sizes
(default 0.05 .. 5 N*m): sizes below the trained one show how far below it a fault is
still seen, larger ones that a large fault is not mistaken for another class (a large
torque step also disturbs the motion, hence the position residuals).

What is measured, per observer that has a classifier, per faulty joint ``j`` of
``[diagnosis] fault_joints`` and per size ``f``:

* ``runs_per_cell`` closed-loop runs with an actuator fault ``+-f`` (random sign, unless
  ``random_sign = false``) on joint ``j``, onset uniform in ``[onset_min_s,
  onset_max_s]``, each run (``motion = "varied"``) on its own reference of the
  ``[trajectory]`` family, else on the scenario's reference; noise, signs, onsets,
  references and window draws from ``sub_seed(seed, DETECTABILITY_SEED_KEY, ...)``, so
  none of them is a run of the data set, and the result is a function of the seed (and
  the settings) only;
* the run's onset-labelled fault windows (:func:`~robofdc.diagnosis.design.
  candidate_windows`: windows that hold the onset and at least ``min_fault_s`` of faulty
  time, the windows the data set labels ``actuator``), at most ``windows_per_run`` of
  them, drawn at random;
* the classifier's class of every window from the observer's ``2 n`` residual energies
  (:func:`~robofdc.features.energy_at`); ``actuator``: the share of the cell's windows
  predicted ``actuator``; ``detected``: the share predicted anything but ``normal``.

:func:`detectability` measures, :func:`detectability_figure` draws it and
:func:`format_detectability` writes it as a text table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from robofdc.diagnosis.design import candidate_windows, cap_fault_windows
from robofdc.diagnosis.settings import OBSERVERS, DiagnosisSettings, check_time_base
from robofdc.errors import bad
from robofdc.faults import CLASSES, FaultSpec
from robofdc.features import energy_at, residual_channels
from robofdc.params import check_int, check_real
from robofdc.plotstyle import OBSERVER_COLORS
from robofdc.scenario import Scenario
from robofdc.seeds import sub_seed
from robofdc.trajectory import ReferenceBatch

#: ``sub_seed(seed, DETECTABILITY_SEED_KEY, ...)`` seeds the detectability runs: ``0``
#: signs and onsets, ``1`` reference draws, ``2`` window draws, ``3, chunk`` noise.
DETECTABILITY_SEED_KEY = 10
#: Actuator fault sizes of the sweep, N*m.
DEFAULT_SIZES_NM: tuple[float, ...] = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
#: Class index of an actuator fault in :data:`~robofdc.faults.CLASSES`.
ACTUATOR = CLASSES.index("actuator")


class DetectabilityDesign(NamedTuple):
    """The runs and windows of a detectability sweep.

    Runs are in cell order: size-major, then joint, then repeat (run ``r`` is repeat
    ``r % k`` of joint ``joints[(r // k) % n_j]`` at size ``sizes_Nm[r // (k n_j)]``).

    Attributes
    ----------
    specs : list of FaultSpec
        One actuator fault per run (``actuator_Nm = +-size``, N*m; ``onset_s``, s).
    size_index, joint_index : ndarray of shape (n_runs,), int64
        Index of each run's size in ``sizes_Nm`` and of its joint in ``joints``.
    run_steps : ndarray of shape (n_runs,), int64
        Ticks each run needs (its last window ends by then).
    run, start : ndarray of shape (n_windows,), int64
        Run index and first tick of every scored window, sorted by run then start.
    window : int
        Window length, ticks.
    sizes_Nm : tuple of float
    joints : tuple of int
        Faulty joints, 1..n.
    references : ReferenceBatch or trajectory
        One reference per run (a batch), or the one every run follows.
    """

    specs: list
    size_index: np.ndarray
    joint_index: np.ndarray
    run_steps: np.ndarray
    run: np.ndarray
    start: np.ndarray
    window: int
    sizes_Nm: tuple
    joints: tuple
    references: Any


def detectability_design(scenario: Scenario, settings: DiagnosisSettings, seed: int, *,
                         sizes_Nm: Sequence[float] = DEFAULT_SIZES_NM, runs_per_cell: int = 4,
                         windows_per_run: int = 25, references=None) -> DetectabilityDesign:
    """Draw the runs and windows of :func:`detectability` (no simulation).

    Parameters
    ----------
    scenario : Scenario
        Time base (``[simulation]``) and reference (``[trajectory]``).
    settings : DiagnosisSettings
        Window, hop, warm-up, onset range, ``min_fault_s``, ``fault_joints``,
        ``motion``, ``random_sign``.
    seed : int
    sizes_Nm : sequence of float
        Actuator fault sizes, N*m (> 0).
    runs_per_cell : int
        Runs per (size, joint).
    windows_per_run : int
        Most onset windows scored per run, drawn at random.
    references : ReferenceBatch or trajectory, optional
        The runs' references instead of the default draws: a batch of one per run (in
        the run order above) or one trajectory every run follows.

    Returns
    -------
    DetectabilityDesign
    """
    sizes = tuple(check_real("sizes_Nm", s, low=0.0, low_open=True, high=1e6)
                  for s in sizes_Nm)
    if not sizes:
        raise bad("sizes_Nm", "at least one fault size, N*m", sizes_Nm)
    k = check_int("runs_per_cell", runs_per_cell, low=1)
    cap = check_int("windows_per_run", windows_per_run, low=1)
    check_time_base(scenario, settings)
    sim = scenario.simulation
    dt = sim.dt
    window, hop, warm = settings.ticks(sim.rate_hz)
    joints = tuple(settings.fault_joints)
    n_runs = len(sizes) * len(joints) * k
    cell = np.arange(n_runs) // k
    size_index = cell // len(joints)
    joint_index = cell % len(joints)

    rng = np.random.default_rng(sub_seed(seed, DETECTABILITY_SEED_KEY, 0))
    sign = rng.choice([-1.0, 1.0], size=n_runs) if settings.random_sign else np.ones(n_runs)
    onset = rng.uniform(settings.onset_min_s, settings.onset_max_s, size=n_runs)
    specs = [FaultSpec(kind="actuator", joint=(joints[joint_index[r]],),
                       actuator_Nm=float(sign[r] * sizes[size_index[r]]),
                       onset_s=float(onset[r])) for r in range(n_runs)]
    onset_tick = np.asarray([int(math.ceil(s.onset_s / dt - 1e-9)) for s in specs],
                            dtype=np.int64)
    run_steps = np.minimum(onset_tick + window + 1, sim.n_steps)
    run, start, label = candidate_windows(
        np.full(n_runs, ACTUATOR, dtype=np.int8), onset_tick, int(run_steps.max()), window,
        hop, warm, settings.fault_ticks(sim.rate_hz))
    fault = label == ACTUATOR  # the onset windows; those wholly before the onset go
    run, start, label = cap_fault_windows(
        run[fault], start[fault], label[fault], cap,
        np.random.default_rng(sub_seed(seed, DETECTABILITY_SEED_KEY, 2)))

    if references is None:
        references = (scenario.trajectory.draw(sub_seed(seed, DETECTABILITY_SEED_KEY, 1),
                                               n_runs)
                      if settings.motion == "varied" else scenario.trajectory)
    elif isinstance(references, ReferenceBatch) and references.n_runs != n_runs:
        raise bad("references", f"a ReferenceBatch of {n_runs} runs (one per run)",
                  references.n_runs)
    return DetectabilityDesign(specs, size_index.astype(np.int64),
                               joint_index.astype(np.int64), run_steps.astype(np.int64),
                               run, start, window, sizes, joints, references)


def detectability(scenario: Scenario, settings: DiagnosisSettings,
                  observers: Mapping[str, Any], classifiers: Mapping[str, Any], plant,
                  controller, seed: int, *, sizes_Nm: Sequence[float] = DEFAULT_SIZES_NM,
                  runs_per_cell: int = 4, windows_per_run: int = 25, references=None) -> dict:
    """Share of actuator-fault onset windows each trained diagnosis recognises, per
    faulty joint and fault size.

    Parameters
    ----------
    scenario : Scenario
    settings : DiagnosisSettings
        As for the data set (window, hop, warm-up, onset range, ``min_fault_s``,
        ``fault_joints``, ``motion``, ``chunk_runs``).
    observers : dict of str -> Observer
        Built observers (:class:`robofdc.sim.Observer`), e.g. ``Dataset.observers``.
    classifiers : dict of str -> estimator
        Fitted classifiers (e.g. :func:`robofdc.classify.make_svm`) of the observers of
        the same name: ``predict`` maps residual energies of shape (n_windows, 2 n)
        (float32; rad^2, then (N*m)^2) to class indices of :data:`~robofdc.faults.CLASSES`.
        Observers without one are not scored.
    plant : RobotModel
        The simulated robot (:func:`robofdc.scenario.build_models`).
    controller : Controller
        The closed loop's controller (e.g. :func:`robofdc.control.baseline_controller`
        on the observers' nominal model, as in the data set).
    seed : int
    sizes_Nm, runs_per_cell, windows_per_run, references
        See :func:`detectability_design`.

    Returns
    -------
    dict
        JSON-ready: ``sizes_Nm`` (list of n_s floats, N*m), ``joints`` (list of n_j
        ints), ``runs_per_cell``, ``windows`` (windows scored per observer),
        ``trained_actuator_Nm`` (``|[fault] actuator_Nm|``, the size the classifiers
        were trained on) and ``observers``: ``{name: {"actuator": [[share per size] per
        joint], "detected": [[...]]}}``, shares in [0, 1] (n_j lists of n_s floats).
    """
    from robofdc.sim import run_observer, simulate_scenario  # numba: loaded when needed
    unknown = [n for n in classifiers if n not in observers]
    if unknown:
        raise bad("classifiers", f"classifiers of the observers ({', '.join(observers)})",
                  unknown)
    names = [n for n in observers if n in classifiers]
    if not names:
        raise bad("classifiers", "at least one fitted classifier", list(classifiers))
    if max(settings.fault_joints) > plant.n_joints:
        raise bad("diagnosis.fault_joints", f"joint numbers 1..{plant.n_joints}",
                  list(settings.fault_joints))
    if references is None:  # the default references: the [trajectory] (family) in limits
        scenario.trajectory.check_limits(plant.q_min, plant.q_max,
                                         family=settings.motion == "varied")
    d = detectability_design(scenario, settings, seed, sizes_Nm=sizes_Nm,
                             runs_per_cell=runs_per_cell, windows_per_run=windows_per_run,
                             references=references)
    dt = scenario.simulation.dt
    pred = {n: np.empty(d.run.size, dtype=np.int64) for n in names}
    # runs ordered by the ticks they need, so that a chunk stops near its runs' ends
    order = np.argsort(d.run_steps, kind="stable")
    per_run = isinstance(d.references, ReferenceBatch)
    chunk = settings.chunk_runs
    for ci, r0 in enumerate(range(0, order.size, chunk)):
        idx = order[r0:r0 + chunk]
        res = simulate_scenario(scenario, [d.specs[i] for i in idx],
                                sub_seed(seed, DETECTABILITY_SEED_KEY, 3, ci), plant,
                                controller, int(d.run_steps[idx].max()),
                                references=d.references.subset(idx) if per_run
                                else d.references)
        local = np.full(order.size, -1, dtype=np.int64)
        local[idx] = np.arange(idx.size)
        rows = np.flatnonzero(local[d.run] >= 0)
        for name in names:
            out = run_observer(observers[name], res.y, res.tau_meas, dt)
            ch = residual_channels(out.position_residual, out.torque_residual)
            X = energy_at(ch, local[d.run[rows]], d.start[rows], d.window).astype(np.float32)
            del out, ch
            if not np.all(np.isfinite(X)):
                raise FloatingPointError(f"observer {name} produced non-finite residuals")
            pred[name][rows] = np.asarray(classifiers[name].predict(X), dtype=np.int64)
        del res

    n_s, n_j = len(d.sizes_Nm), len(d.joints)
    cell = d.joint_index[d.run] * n_s + d.size_index[d.run]
    count = np.bincount(cell, minlength=n_j * n_s).astype(float)

    def share(hit: np.ndarray) -> list:
        hits = np.bincount(cell, weights=hit.astype(float), minlength=n_j * n_s)
        s = np.divide(hits, count, out=np.full(count.shape, np.nan), where=count > 0)
        return s.reshape(n_j, n_s).tolist()

    return {"sizes_Nm": [float(s) for s in d.sizes_Nm], "joints": [int(j) for j in d.joints],
            "runs_per_cell": int(runs_per_cell), "windows": int(d.run.size),
            "trained_actuator_Nm": float(abs(scenario.fault.actuator_Nm)),
            "observers": {n: {"actuator": share(pred[n] == ACTUATOR),
                              "detected": share(pred[n] != 0)} for n in names}}


def _observer_order(names) -> list[str]:
    return [n for n in OBSERVERS if n in names] + [n for n in names if n not in OBSERVERS]


def detectability_figure(result: Mapping[str, Any], path) -> None:
    """Detectability per observer: share of onset windows recognised as actuator
    against the fault size, one line per faulty joint, written to ``path`` (PNG).

    ``result`` is :func:`detectability`'s. One panel per observer; x: fault size,
    N*m (log axis); y: share recognised as actuator (solid) and as any fault (dotted,
    same colour); a vertical line at the size the classifiers were trained on.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = _observer_order(result["observers"])
    sizes = np.asarray(result["sizes_Nm"], dtype=float)
    width = 3.6 * len(names) + 2.0
    fig, axes = plt.subplots(1, len(names), figsize=(width, 4.0), squeeze=False, sharey=True)
    fig.subplots_adjust(left=0.65 / width, right=1 - 1.35 / width, bottom=0.14, top=0.76,
                        wspace=0.12)
    colors = plt.get_cmap("tab10")
    trained = result.get("trained_actuator_Nm")
    for ax, name in zip(axes[0], names):
        r = result["observers"][name]
        for i, j in enumerate(result["joints"]):
            c = colors(i % 10)
            ax.plot(sizes, r["actuator"][i], color=c, marker="o", ms=3.5, lw=1.2,
                    label=f"joint {j}")
            ax.plot(sizes, r["detected"][i], color=c, ls=":", lw=0.9)
        if trained:
            ax.axvline(trained, color="k", ls="--", lw=0.8, label="trained size")
        ax.set_xscale("log")
        ax.set_xticks(sizes, [f"{s:g}" for s in sizes])
        ax.minorticks_off()
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("actuator fault size [N m]")
        ax.set_title(name, color=OBSERVER_COLORS.get(name, "k"))
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
    axes[0, 0].set_ylabel("share of onset windows")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1 - 1.3 / width, 0.5),
               fontsize=8)
    fig.suptitle("Detectability: recognised as actuator (solid), as any fault (dotted)\n"
                 f"{result['runs_per_cell']} runs per point, {result['windows']} windows")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def format_detectability(result: Mapping[str, Any]) -> str:
    """:func:`detectability`'s result as a text table (``table3.txt``): one row per
    (joint, size), one column per observer, ``actuator % (detected %)``."""
    names = _observer_order(result["observers"])
    trained = result.get("trained_actuator_Nm")
    lines = ["Detectability: onset windows of actuator faults recognised as actuator, % "
             "(in brackets: as any fault)",
             f"{result['runs_per_cell']} runs per joint and size, {result['windows']} windows"
             + (f"; classifiers trained at {trained:g} N*m" if trained else ""),
             f"{'joint':<7}{'size N*m':>10}" + "".join(f"{n:>16}" for n in names)]
    for i, j in enumerate(result["joints"]):
        for k, s in enumerate(result["sizes_Nm"]):
            cells = "".join(
                f"{100 * result['observers'][n]['actuator'][i][k]:>9.1f} "
                f"({100 * result['observers'][n]['detected'][i][k]:5.1f})" for n in names)
            lines.append(f"{j:<7}{s:>10g}" + cells)
    return "\n".join(lines)
