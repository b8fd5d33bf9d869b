"""``robofdc diagnose``: the paper's fault-diagnosis experiment (Sec. 3.2, 4.1-4.2).

Pipeline (``docs/diagnosis.md`` gives the reasoning behind every choice)::

    design runs -> simulate (closed loop, numba batch) -> run the four observers
    offline on (y, tau_meas) -> residual energies per window (Eq. 23) -> split
    (by run, or the paper's random split) -> SVM per observer + baselines -> metrics,
    figures (Figs. 3-7), Table 3

Data-set design (defaults of :class:`DiagnosisSettings`):

* every run follows the scenario's reference at ``[simulation] rate_hz``, with its own
  measurement noise, for ``[simulation] duration_s`` (onset labels: until the last
  possible onset window ends, ``onset_max_s + window_s``);
* a fault run has one fault on one joint drawn uniformly from ``fault_joints``, with a
  random sign, the scenario's magnitudes (``[fault] actuator_Nm``, ``sensor_deg``) and
  an onset drawn uniformly in ``[onset_min_s, onset_max_s]``; the same number of runs
  per fault class, and normal runs (every fourth round with onset labels);
* a window ``[s, s + W)`` is a *candidate* sample if it starts after ``warmup_s``
  (observer and controller start-up transients) and either lies wholly before the
  onset or is a normal run's (label ``normal``), or is a fault window (label = the
  run's fault class): with ``labels = "onset"`` (default) a window that holds the onset
  and at least ``min_fault_s`` of faulty time, with ``"post-onset"`` a window that
  starts at or after the onset; every other window is left out;
* each class keeps exactly ``samples / 4`` candidates, drawn at random without
  replacement (the simulated candidates outnumber them by a design margin).

The neural network of NHVSO/ANHVSO is trained on ``nn_train_runs`` separate fault-free
runs with their own noise, never on the diagnosis runs.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.report import paper as _paper
from robofdc import __version__
from robofdc.classify import (BASELINES, KERNELS, LOSSES, class_accuracy, confusion,
                              make_baseline, make_svm)
from robofdc.config import SCENARIO_SECTIONS, as_dict, to_toml
from robofdc.errors import bad
from robofdc.faults import CLASSES, FaultSpec
from robofdc.features import FEATURE_NAMES, energy_at, residual_channels
from robofdc.io import atomic_outputs, write_table
from robofdc.params import (check_bool, check_choice, check_int, check_real, param,
                            set_field)
from robofdc.plotstyle import OBSERVER_COLORS
from robofdc.scenario import Scenario
from robofdc.seeds import sub_seed

#: Observers compared, in the order of the paper's discussion.
OBSERVERS: tuple[str, ...] = ("VSO", "HVSO", "NHVSO", "ANHVSO")
#: Splits.
SPLITS: tuple[str, ...] = ("run", "random")
#: Which windows of a fault run carry its fault label (``[diagnosis] labels``).
LABELLINGS: tuple[str, ...] = ("onset", "post-onset")
#: Onset labels: one normal run per this many runs of each fault class.
NORMAL_RUN_EVERY = 4
#: Paper Table 3, per-class accuracy in % (quoted, from :mod:`robofdc.report.paper`).
PAPER_TABLE3: dict[str, dict[str, float]] = {k: dict(v) for k, v in _paper.TABLE3.items()}
#: Default total number of samples of the command (a quick run); 2,000,000 is paper scale.
QUICK_SAMPLES = 40_000
PAPER_SAMPLES = 2_000_000


@dataclass(frozen=True)
class DiagnosisSettings:
    """``[diagnosis]``: data-set design, split and classifiers of ``robofdc diagnose``."""

    window_s: float = param(0.3, "s", "energy window length (Eq. 23); 300 ticks at 1 kHz: "
                            "three time constants 1/psi of the torque residual, so that an "
                            "actuator step reaches 95 % of its size inside one window")
    hop_s: float = param(0.001, "s", "distance between window starts (rounded to ticks, >= 1)")
    warmup_s: float = param(0.8, "s", "no window starts before this (observer start-up "
                            "transient: the torque residual settles in ~0.7 s)")
    onset_min_s: float = param(1.0, "s", "earliest fault onset (uniform in [min, max])")
    onset_max_s: float = param(2.0, "s", "latest fault onset")
    labels: str = param("onset", "-", "fault windows of a fault run: onset (windows that "
                        "hold the onset and at least min_fault_s of faulty time: a step "
                        "fault is observable at its onset) | post-onset (every window "
                        "that starts at or after the onset)")
    min_fault_s: float = param(0.1, "s", "onset labels: least faulty time in a fault "
                               "window (one time constant 1/psi of the torque residual); at most "
                               "the window")
    fault_joints: tuple[int, ...] = param((1, 2, 3, 4, 5, 6), "-",
                                          "joints a fault is drawn on, uniformly, 1..6")
    min_runs_per_class: int = param(8, "-", "fewest runs per class (so that a split by run "
                                    "has several runs per class on each side)")
    random_sign: bool = param(True, "-", "draw each fault's sign at random (else positive)")
    test_fraction: float = param(0.25, "-", "share of the samples in the test set (paper: 0.25)")
    C: float = param(1.0, "-", "SVM slack penalty (Eq. 25)")
    loss: str = param("squared_hinge", "-", "SVM slack loss: squared_hinge (L2, fast) | hinge (L1, Eq. 25)")
    rbf_components: int = param(200, "-", "Nystroem landmarks per binary Gaussian SVM")
    rbf_gamma: float = param(0.0, "-", "Gaussian width on standardised log energies; 0 = 1/12")
    baselines: tuple[str, ...] = param(("knn", "cart", "mlp"), "-",
                                       "baseline classifiers: knn | cart | mlp (empty: none)")
    baseline_train_samples: int = param(100_000, "-",
                                        "training samples of each baseline, stratified "
                                        "random subset of the training set; 0 = all")
    knn_neighbors: int = param(5, "-", "k of the k-NN baseline")
    nn_train_runs: int = param(16, "-", "fault-free runs the NHVSO/ANHVSO network is trained on")
    chunk_runs: int = param(128, "-", "runs simulated together (memory ~ 1.5 MB per run-second)")
    save_dataset: bool = param(True, "-", "write dataset.parquet (features, labels, run, time)")
    figures: bool = param(True, "-", "write the figures")

    def __post_init__(self) -> None:
        for name in ("window_s", "hop_s"):
            set_field(self, name, check_real(name, getattr(self, name), low=0.0,
                                             low_open=True, high=1e4))
        for name in ("warmup_s", "onset_min_s", "onset_max_s"):
            set_field(self, name, check_real(name, getattr(self, name), low=0.0, high=1e5))
        set_field(self, "labels", check_choice("labels", self.labels, LABELLINGS))
        set_field(self, "min_fault_s", check_real("min_fault_s", self.min_fault_s, low=0.0,
                                                  low_open=True, high=1e4))
        if self.onset_max_s < self.onset_min_s:
            raise bad("onset_max_s", f"a time >= onset_min_s = {self.onset_min_s:g}",
                      self.onset_max_s)
        joints = self.fault_joints
        if isinstance(joints, int) and not isinstance(joints, bool):
            joints = (joints,)
        if isinstance(joints, str) or not hasattr(joints, "__len__") or len(joints) == 0:
            raise bad("fault_joints", "a non-empty list of joint numbers 1..6", self.fault_joints)
        set_field(self, "fault_joints",
                  tuple(check_int("fault_joints", j, low=1, high=6) for j in joints))
        set_field(self, "min_runs_per_class", check_int("min_runs_per_class",
                                                        self.min_runs_per_class, low=2))
        set_field(self, "random_sign", check_bool("random_sign", self.random_sign))
        set_field(self, "test_fraction", check_real("test_fraction", self.test_fraction,
                                                    low=0.0, low_open=True, high=0.9))
        set_field(self, "C", check_real("C", self.C, low=0.0, low_open=True, high=1e6))
        set_field(self, "loss", check_choice("loss", self.loss, LOSSES))
        set_field(self, "rbf_components", check_int("rbf_components", self.rbf_components,
                                                    low=1, high=100_000))
        set_field(self, "rbf_gamma", check_real("rbf_gamma", self.rbf_gamma, low=0.0))
        names = self.baselines
        if isinstance(names, str):
            names = (names,)
        set_field(self, "baselines", tuple(check_choice("baselines", b, BASELINES) for b in names))
        set_field(self, "baseline_train_samples", check_int(
            "baseline_train_samples", self.baseline_train_samples, low=0))
        set_field(self, "knn_neighbors", check_int("knn_neighbors", self.knn_neighbors, low=1))
        set_field(self, "nn_train_runs", check_int("nn_train_runs", self.nn_train_runs,
                                                   low=1, high=100_000))
        set_field(self, "chunk_runs", check_int("chunk_runs", self.chunk_runs, low=1,
                                                high=100_000))
        set_field(self, "save_dataset", check_bool("save_dataset", self.save_dataset))
        set_field(self, "figures", check_bool("figures", self.figures))

    def ticks(self, rate_hz: float) -> tuple[int, int, int]:
        """``(window, hop, warmup)`` in ticks at ``rate_hz``."""
        window = max(1, int(round(self.window_s * rate_hz)))
        hop = max(1, int(round(self.hop_s * rate_hz)))
        warm = int(math.ceil(self.warmup_s * rate_hz - 1e-9))
        return window, hop, warm

    def fault_ticks(self, rate_hz: float) -> int:
        """Least faulty ticks of an onset-labelled fault window (``min_fault_s``)."""
        window = self.ticks(rate_hz)[0]
        return min(window, max(1, int(round(self.min_fault_s * rate_hz))))

    def max_run_steps(self, n_steps: int, rate_hz: float) -> int:
        """Ticks the longest data-set run needs: onset labels use nothing after the last
        onset window, so runs end at ``onset_max_s + window_s`` (at most ``n_steps``)."""
        if self.labels != "onset":
            return n_steps
        window = self.ticks(rate_hz)[0]
        return min(n_steps, int(math.ceil(self.onset_max_s * rate_hz - 1e-9)) + window + 1)


#: Sections this module adds to the configuration schema.
CONFIG_SECTIONS: dict[str, type] = {"diagnosis": DiagnosisSettings}


def config_schema() -> dict[str, type]:
    """The sections ``robofdc diagnose`` accepts: scenario, observer gains, diagnosis."""
    schema = dict(SCENARIO_SECTIONS)
    try:
        from robofdc import observers as _obs
        schema.update(getattr(_obs, "CONFIG_SECTIONS", {}))
    except ImportError:  # observers not installed yet: scenario + diagnosis only
        pass
    schema.update(CONFIG_SECTIONS)
    return schema


# --- data-set design ------------------------------------------------------------------

class RunDesign(NamedTuple):
    """The runs of a data set and the windows kept from them.

    Attributes
    ----------
    specs : list of FaultSpec
        One per run (``kind="none"`` for normal runs).
    run_class : ndarray of shape (n_runs,), int8
        Fault class of each run (0 for normal runs).
    run, start : ndarray of shape (n_samples,), int64
        Run index and first tick of each kept window, sorted by run then time.
    label : ndarray of shape (n_samples,), int8
        Class index of each kept window.
    window, hop : int
        Window length and hop, ticks.
    n_steps : int
        Ticks of the longest run.
    dt : float
        Tick period, s.
    run_steps : ndarray of shape (n_runs,), int64
        Ticks each run needs (no kept window ends later); runs are ordered by it.
    """

    specs: list
    run_class: np.ndarray
    run: np.ndarray
    start: np.ndarray
    label: np.ndarray
    window: int
    hop: int
    n_steps: int
    dt: float
    run_steps: np.ndarray


def _seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(seed).spawn(n)


def _candidates(fault_class: np.ndarray, onset_tick: np.ndarray, n_steps: int, window: int,
                hop: int, warm: int, fault_ticks: int | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate windows of runs: (run, start, label), vectorised over runs.

    ``fault_ticks=None``: post-onset labels (a fault window starts at or after the
    onset). Otherwise onset labels: a fault window holds the onset tick and at least
    ``fault_ticks`` faulty ticks (``start <= onset <= start + window - fault_ticks``).
    Windows wholly before the onset are normal; every other window is left out.
    """
    starts = np.arange(warm, n_steps - window + 1, hop, dtype=np.int64)
    n_runs = fault_class.shape[0]
    run = np.repeat(np.arange(n_runs, dtype=np.int64), starts.size)
    s = np.tile(starts, n_runs)
    on = onset_tick[run]
    cls = fault_class[run].astype(np.int8)
    if fault_ticks is None:
        after = (cls > 0) & (s >= on)
    else:
        after = (cls > 0) & (s <= on) & (on <= s + window - fault_ticks)
    before = (cls == 0) | (s + window <= on)
    keep = after | before
    label = np.where(after, cls, 0).astype(np.int8)
    return run[keep], s[keep], label[keep]


def design_runs(scenario: Scenario, settings: DiagnosisSettings, samples: int, seed: int,
                margin: float = 0.1) -> RunDesign:
    """Choose the runs and the windows of a data set of ``samples`` samples.

    Parameters
    ----------
    scenario : Scenario
        Time base (``[simulation]``) and fault magnitudes (``[fault]``).
    settings : DiagnosisSettings
    samples : int
        Total samples; a multiple of 4 (one quarter per class).
    seed : int
    margin : float
        Candidate surplus per fault class the number of runs is sized for.

    Returns
    -------
    RunDesign
    """
    samples = check_samples(samples)
    n_per_class = samples // len(CLASSES)
    sim = scenario.simulation
    dt = sim.dt
    n_steps = settings.max_run_steps(sim.n_steps, sim.rate_hz)
    window, hop, warm = settings.ticks(sim.rate_hz)
    check_time_base(scenario, settings)
    onset_labels = settings.labels == "onset"
    fault_ticks = settings.fault_ticks(sim.rate_hz) if onset_labels else None
    s_design, = _seeds(seed, 1)
    rng = np.random.default_rng(s_design)

    t_on = 0.5 * (settings.onset_min_s + settings.onset_max_s)
    if onset_labels:  # fault windows per fault run
        post_mean = max(1.0, (window - fault_ticks) / hop + 1)
    else:
        post_mean = max(1.0, (n_steps - window - t_on / dt) / hop + 1)
    runs_per_class = max(settings.min_runs_per_class,
                         int(math.ceil((1.0 + margin) * n_per_class / post_mean)))

    act_mag = abs(scenario.fault.actuator_Nm)
    sen_mag = abs(scenario.fault.sensor_deg)
    specs: list[FaultSpec] = []
    run_class: list[int] = []

    def draw(kind: str) -> FaultSpec:
        joint = int(rng.choice(settings.fault_joints))
        sa, ss = (rng.choice([-1.0, 1.0], size=2) if settings.random_sign else (1.0, 1.0))
        onset = float(rng.uniform(settings.onset_min_s, settings.onset_max_s))
        return FaultSpec(kind=kind, joint=(joint,), actuator_Nm=sa * act_mag,
                         sensor_deg=ss * sen_mag, onset_s=onset)

    # Interleave classes so that every chunk of runs holds all four. Onset labels take
    # few fault windows per run but leave hundreds of normal windows before each onset,
    # so a normal run is simulated only every NORMAL_RUN_EVERY rounds (at least
    # min_runs_per_class of them).
    normal_every = NORMAL_RUN_EVERY if onset_labels else 1
    rounds = 0
    while True:
        while rounds < runs_per_class:
            for c, kind in enumerate(("none",) + CLASSES[1:]):
                if c == 0 and rounds % normal_every and rounds >= settings.min_runs_per_class:
                    continue
                specs.append(FaultSpec(kind="none", onset_s=0.0) if c == 0 else draw(kind))
                run_class.append(c)
            rounds += 1
        rc = np.asarray(run_class, dtype=np.int8)
        onset_tick = np.asarray([int(math.ceil(s.onset_s / dt - 1e-9)) for s in specs])
        run, start, label = _candidates(rc, onset_tick, n_steps, window, hop, warm,
                                        fault_ticks)
        counts = np.bincount(label, minlength=len(CLASSES))
        if counts.min() >= n_per_class:
            break
        runs_per_class += max(1, int(math.ceil(runs_per_class * 0.1)))

    if onset_labels:
        # Nothing after a fault run's last onset window is used: order the runs by the
        # ticks they need so that each simulated chunk stops near its runs' own ends
        # (a fifth fewer ticks at the defaults than simulating every run to the end).
        # Every kept window of a fault run ends by onset + window, inside its run.
        run_steps = np.where(rc > 0, np.minimum(onset_tick + window + 1, n_steps), n_steps)
        order = np.argsort(run_steps, kind="stable")
        specs = [specs[i] for i in order]
        rc, onset_tick, run_steps = rc[order], onset_tick[order], run_steps[order]
        run, start, label = _candidates(rc, onset_tick, n_steps, window, hop, warm,
                                        fault_ticks)
    else:
        run_steps = np.full(rc.shape, n_steps, dtype=np.int64)

    # Exactly n_per_class windows per class, drawn without replacement.
    _, s_pick = _seeds(seed, 2)
    pick_rng = np.random.default_rng(s_pick)
    keep = np.concatenate([pick_rng.choice(np.flatnonzero(label == c), n_per_class,
                                           replace=False) for c in range(len(CLASSES))])
    keep.sort()  # candidates are in (run, start) order already
    return RunDesign(specs, rc, run[keep], start[keep], label[keep], window, hop, n_steps, dt,
                     run_steps.astype(np.int64))


def check_samples(samples: Any) -> int:
    """A total sample count: positive and a multiple of the 4 classes."""
    n = check_int("--samples", samples, low=len(CLASSES))
    if n % len(CLASSES):
        raise bad("--samples", f"a multiple of {len(CLASSES)} (one quarter per class)", samples)
    return n


def check_time_base(scenario: Scenario, settings: DiagnosisSettings) -> None:
    """Refuse windows and onsets that do not fit in a run."""
    sim = scenario.simulation
    window, _, warm = settings.ticks(sim.rate_hz)
    if warm + window > sim.n_steps:
        raise bad("diagnosis.window_s", f"warmup_s + window_s <= the run's "
                  f"{sim.duration_s:g} s", f"{settings.warmup_s:g} + {settings.window_s:g} s")
    if settings.onset_max_s * sim.rate_hz + window > sim.n_steps:
        raise bad("diagnosis.onset_max_s",
                  f"onset_max_s + window_s <= the run's {sim.duration_s:g} s",
                  f"{settings.onset_max_s:g} + {settings.window_s:g} s")
    if settings.onset_min_s < settings.warmup_s:
        raise bad("diagnosis.onset_min_s", f"a time >= warmup_s = {settings.warmup_s:g} s",
                  settings.onset_min_s)


# --- split ----------------------------------------------------------------------------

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


# --- data generation ------------------------------------------------------------------

ObserverFactory = Callable[[Any, np.ndarray, np.ndarray, float], Mapping[str, Any]]


def default_observers(nominal, y: np.ndarray, tau: np.ndarray, dt: float, gains=None
                      ) -> dict[str, Any]:
    """The paper's four observers, the network trained on fault-free ``(y, tau)``.

    Parameters
    ----------
    nominal : RobotModel
        Model the observers use (never the plant).
    y, tau : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position (rad) and torque (N*m) of fault-free runs.
    dt : float
        Tick period, s.
    gains : ObserverGains, optional
    """
    from robofdc.observers import ObserverGains, observer_bank, train_torque_network
    net = train_torque_network(nominal, y, tau, dt)
    return dict(observer_bank(nominal, net, gains if gains is not None else ObserverGains()))


class Dataset(NamedTuple):
    """Features of every observer for the designed windows.

    Attributes
    ----------
    features : dict of str -> ndarray of shape (n_samples, 12), float32
        Residual energies per observer (columns :data:`FEATURE_NAMES`).
    label, run, start : ndarray of shape (n_samples,)
    fault_joint : ndarray of shape (n_samples,), int8
        Faulty joint of the sample's run (0 for normal samples).
    design : RunDesign
    examples : dict
        Residual series of the figure runs, per observer (see :func:`_example_runs`).
    timings : dict of str -> float
        Seconds spent per stage.
    observers : dict of str -> Observer
        The observers the features come from (what :mod:`robofdc.persist` saves).
    """

    features: dict
    label: np.ndarray
    run: np.ndarray
    start: np.ndarray
    fault_joint: np.ndarray
    design: RunDesign
    examples: dict
    timings: dict
    observers: dict | None = None


def generate_dataset(scenario: Scenario, settings: DiagnosisSettings, samples: int, seed: int,
                     *, observer_factory: ObserverFactory | None = None, gains=None,
                     progress: Callable[[str], None] | None = None) -> Dataset:
    """Simulate the designed runs and compute every observer's residual energies.

    Parameters
    ----------
    scenario : Scenario
    settings : DiagnosisSettings
    samples : int
        Total samples, a multiple of 4.
    seed : int
        Seed of the design, the noise, the network's training runs and the split.
    observer_factory : callable, optional
        ``(nominal, y, tau, dt) -> {name: Observer}`` built from fault-free runs;
        default :func:`default_observers` (the paper's four).
    gains : ObserverGains, optional
        For the default factory.
    progress : callable, optional
        Called with a one-line status message.

    Returns
    -------
    Dataset
    """
    from robofdc.control import baseline_controller
    from robofdc.scenario import build_models
    from robofdc.sim import run_observer, simulate_scenario

    say = progress or (lambda msg: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    design = design_runs(scenario, settings, samples, seed)
    plant, nominal = build_models(scenario)
    scenario.trajectory.check_limits(plant.q_min, plant.q_max)
    controller = baseline_controller(scenario, nominal)
    dt = design.dt

    # Fault-free training runs of the network: their own noise seed, not in the data.
    t = time.perf_counter()
    train_specs = [FaultSpec(kind="none", onset_s=0.0)] * settings.nn_train_runs
    tr = simulate_scenario(scenario, train_specs, sub_seed(seed, 4), plant, controller)
    timings["nn_train_sim_s"] = time.perf_counter() - t
    t = time.perf_counter()
    if observer_factory is None:
        observers = default_observers(nominal, tr.y, tr.tau_meas, dt, gains)
    else:
        observers = dict(observer_factory(nominal, tr.y, tr.tau_meas, dt))
    del tr
    timings["nn_train_s"] = time.perf_counter() - t
    names = list(observers)
    say(f"observers ready ({', '.join(names)}); simulating {len(design.specs)} runs")

    # Figure runs: the scenario's [fault] joint and magnitudes, onset mid-range.
    onset_fig = 0.5 * (settings.onset_min_s + settings.onset_max_s)
    example_specs = [replace(scenario.fault, kind=k, onset_s=onset_fig)
                     for k in FAULT_KINDS_ORDER]
    ex_res = None
    n = design.run.shape[0]
    feats = {name: np.empty((n, len(FEATURE_NAMES)), dtype=np.float32) for name in names}
    bounds = np.searchsorted(design.run, np.arange(0, len(design.specs) + 1))
    sim_s = obs_s = 0.0
    chunk = settings.chunk_runs
    for ci, r0 in enumerate(range(0, len(design.specs), chunk)):
        r1 = min(r0 + chunk, len(design.specs))
        rows = slice(bounds[r0], bounds[r1])
        if rows.stop == rows.start:
            continue
        t = time.perf_counter()
        specs = design.specs[r0:r1]
        if ci == 0:  # the figure runs ride along with the first chunk (one loop less)
            specs = specs + example_specs
        steps = int(design.run_steps[r0:r1].max())
        if ci == 0:  # the figure runs need the whole run
            steps = design.n_steps
        res = simulate_scenario(scenario, specs, sub_seed(seed, 5, ci), plant, controller,
                                steps)
        if ci == 0:
            k = r1 - r0
            ex_res = res._replace(**{f: getattr(res, f)[k:] for f in _RUN_FIELDS})
            res = res._replace(**{f: getattr(res, f)[:k] for f in _RUN_FIELDS})
        sim_s += time.perf_counter() - t
        t = time.perf_counter()
        local = design.run[rows] - r0
        for name, obs in observers.items():
            out = run_observer(obs, res.y, res.tau_meas, dt)
            ch = residual_channels(out.position_residual, out.torque_residual)
            feats[name][rows] = energy_at(ch, local, design.start[rows], design.window)
            del out, ch
        obs_s += time.perf_counter() - t
        say(f"runs {r1}/{len(design.specs)}")
    timings["simulate_s"] = sim_s
    timings["observers_features_s"] = obs_s

    t = time.perf_counter()
    examples = _example_runs(scenario, observers, ex_res)
    examples["onset_s"] = onset_fig
    timings["examples_s"] = time.perf_counter() - t
    run_joint = np.asarray([0 if s.kind == "none" else s.joint[0] for s in design.specs],
                           dtype=np.int8)
    fault_joint = np.where(design.label > 0, run_joint[design.run], 0).astype(np.int8)
    timings["dataset_s"] = time.perf_counter() - t0
    for name, f in feats.items():
        if not np.all(np.isfinite(f)):
            raise FloatingPointError(f"observer {name} produced non-finite residuals")
    return Dataset(feats, design.label, design.run, design.start, fault_joint, design,
                   examples, timings, observers)


def _example_runs(scenario: Scenario, observers: Mapping[str, Any], res) -> dict:
    """Residuals of the figure runs: normal and each fault with the scenario's ``[fault]``.

    ``res`` holds the four runs (``FAULT_KINDS_ORDER``), simulated with the first chunk.
    Returns ``{"t": (n_steps,), "joint": j, "onset_s": s, observer: {class: (pos, tau)}}``
    with ``pos`` (rad) and ``tau`` (N*m) of shape (n_steps,): the faulty joint's residuals.
    """
    from robofdc.sim import run_observer
    f = scenario.fault
    j = f.joint[0] - 1
    out: dict[str, Any] = {"t": res.t, "joint": f.joint[0], "onset_s": None}
    for name, obs in observers.items():
        o = run_observer(obs, res.y, res.tau_meas, scenario.simulation.dt)
        out[name] = {c: (o.position_residual[i, :, j].copy(), o.torque_residual[i, :, j].copy())
                     for i, c in enumerate(CLASSES)}
    return out


_RUN_FIELDS = ("q", "qd", "y", "tau", "tau_meas", "fault_class", "fault_joint")
FAULT_KINDS_ORDER = ("none", "actuator", "sensor", "actuator-sensor")


# --- training and evaluation ----------------------------------------------------------

def _stratified_subset(y: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    if n <= 0 or n >= y.size:
        return np.arange(y.size)
    classes = np.unique(y)
    idx = [rng.choice(np.flatnonzero(y == c), min(int(np.sum(y == c)), n // classes.size),
                      replace=False) for c in classes]
    return np.sort(np.concatenate(idx))


def evaluate(features: Mapping[str, np.ndarray], label: np.ndarray, train: np.ndarray,
             test: np.ndarray, settings: DiagnosisSettings, kernel: str, seed: int,
             progress: Callable[[str], None] | None = None,
             fitted: dict | None = None) -> dict[str, Any]:
    """Train the SVM (and the baselines) per observer and score them on the test set.

    ``fitted``, when given, receives each observer's trained SVM pipeline by name.

    Returns
    -------
    dict
        ``{observer: {"accuracy": {class: fraction, "average": fraction},
        "confusion": [[count]], "svm_fit_s": s, "svm_predict_s": s,
        "baselines": {name: {"accuracy": ..., "confusion": ..., "train_samples": n,
        "fit_s": s, "predict_s": s}}}}``
    """
    kernel = check_choice("--kernel", kernel, KERNELS)
    say = progress or (lambda msg: None)
    y_tr, y_te = label[train], label[test]
    sub = _stratified_subset(y_tr, settings.baseline_train_samples,
                             np.random.default_rng(np.random.SeedSequence([seed, 7])))
    out: dict[str, Any] = {}
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    for name, X in features.items():
        X_tr, X_te = X[train].astype(float), X[test].astype(float)
        model = make_svm(kernel, C=settings.C, loss=settings.loss,
                         n_components=settings.rbf_components,
                         gamma=settings.rbf_gamma or None, seed=seed)
        t = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            model.fit(X_tr, y_tr)
        fit_s = time.perf_counter() - t
        if fitted is not None:
            fitted[name] = model
        t = time.perf_counter()
        pred = model.predict(X_te)
        entry: dict[str, Any] = {
            "accuracy": class_accuracy(y_te, pred),
            "confusion": confusion(y_te, pred).tolist(),
            "svm_fit_s": fit_s, "svm_predict_s": time.perf_counter() - t,
            "svm_converged": not any(issubclass(w.category, ConvergenceWarning) for w in caught),
            "baselines": {},
        }
        say(f"{name}: SVM ({kernel}) average accuracy {entry['accuracy']['average']:.4f} "
            f"(fit {fit_s:.1f} s)")
        for b in settings.baselines:
            est = make_baseline(b, seed=seed, knn_neighbors=settings.knn_neighbors)
            t = time.perf_counter()
            est.fit(X_tr[sub], y_tr[sub])
            b_fit = time.perf_counter() - t
            t = time.perf_counter()
            bp = est.predict(X_te)
            entry["baselines"][b] = {"accuracy": class_accuracy(y_te, bp),
                                     "confusion": confusion(y_te, bp).tolist(),
                                     "train_samples": int(sub.size), "fit_s": b_fit,
                                     "predict_s": time.perf_counter() - t}
        out[name] = entry
    return out


# --- reporting ------------------------------------------------------------------------

def format_table3(metrics: Mapping[str, Any]) -> str:
    """Paper Table 3 beside ours (SVM per observer, per-class accuracy, %)."""
    obs = metrics["observers"]
    cols = [n for n in OBSERVERS if n in obs] + [n for n in obs if n not in OBSERVERS]
    rows = list(CLASSES) + ["average"]
    head = f"{'class':<16}" + "".join(f"{n + ' paper':>14}{n + ' ours':>13}" for n in cols)
    lines = [f"Table 3: SVM ({metrics['kernel']}) per-class accuracy, % "
             f"(split by {metrics['split']}, {metrics['samples']} samples, "
             f"{metrics['dataset']['test_samples']} test)", head]
    for r in rows:
        cells = []
        for n in cols:
            p = PAPER_TABLE3.get(n, {}).get(r)
            cells.append(f"{'-' if p is None else f'{p:.1f}':>14}")
            cells.append(f"{100 * obs[n]['accuracy'][r]:>13.1f}")
        lines.append(f"{r:<16}" + "".join(cells))
    return "\n".join(lines)


def _fig_residuals(examples: Mapping[str, Any], name: str, path, dt: float) -> None:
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


def _fig_energies(features: Mapping[str, np.ndarray], label: np.ndarray, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(features)
    styles = {0: ("-", "o"), 1: ("--", "s"), 2: (":", "^"), 3: ("-.", "D")}
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.8 * len(names)), squeeze=False)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.06, top=0.94, wspace=0.25, hspace=0.6)
    joints = np.arange(1, 7)
    for i, name in enumerate(names):
        X = features[name]
        for k, (lo, unit, what) in enumerate(((0, "rad$^2$", "position"),
                                               (6, "(N m)$^2$", "torque"))):
            ax = axes[i, k]
            for c, cls in enumerate(CLASSES):
                m = label == c
                if not m.any():
                    continue
                q = np.quantile(X[m, lo:lo + 6].astype(float), [0.25, 0.5, 0.75], axis=0)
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


def _fig_confusion(results: Mapping[str, Any], path) -> None:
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


def _config_toml(scenario: Scenario, settings: DiagnosisSettings, gains=None) -> str:
    sections: dict[str, Any] = {name: getattr(scenario, name) for name in SCENARIO_SECTIONS}
    if gains is not None:
        sections["observers"] = gains
    sections["diagnosis"] = settings
    return to_toml(sections)


def run_diagnosis(scenario: Scenario, settings: DiagnosisSettings, *, samples: int = QUICK_SAMPLES,
                  split: str = "run", kernel: str = "linear", seed: int = 0,
                  out_dir: str | Path | None = None,
                  progress: Callable[[str], None] | None = None,
                  observer_factory: ObserverFactory | None = None, gains=None,
                  model_path: str | Path | None = None) -> dict:
    """The whole diagnosis experiment; returns the metrics written to ``metrics.json``.

    Parameters
    ----------
    scenario : Scenario
        Time base, noise, model mismatch, fault magnitudes (``[fault]``), reference.
    settings : DiagnosisSettings
    samples : int
        Total samples (windows), a multiple of 4; 2,000,000 is paper scale.
    split : {"run", "random"}
        Train/test split (see :func:`split_indices`).
    kernel : {"linear", "rbf"}
    seed : int
    out_dir : path, optional
        Where ``metrics.json``, ``table3.txt``, ``dataset.parquet`` and the figures go;
        all are committed together (atomically) at the end, nothing if a stage fails.
    progress : callable, optional
        Called with one-line status messages.
    observer_factory : callable, optional
        Replaces the paper's observers (tests); see :func:`generate_dataset`.
    gains : ObserverGains, optional
        Observer gains (``[observers]`` section).
    model_path : path, optional
        Also save the trained pipeline (observers, network, SVMs trained on the
        training split) there, in the :mod:`robofdc.persist` format; committed with
        the other outputs.

    Returns
    -------
    dict
        Metrics; ``metrics["observers"][name]["accuracy"][class]`` in 0..1.
    """
    split = check_choice("--split", split, SPLITS)
    kernel = check_choice("--kernel", kernel, KERNELS)
    samples = check_samples(samples)
    seed = check_int("--seed", seed, low=0, high=2**63 - 1)
    check_time_base(scenario, settings)
    t_all = time.perf_counter()
    data = generate_dataset(scenario, settings, samples, seed, observer_factory=observer_factory,
                            gains=gains, progress=progress)
    train, test = split_indices(data.label, data.run, data.design.run_class, split,
                                settings.test_fraction, seed)
    t = time.perf_counter()
    fitted: dict[str, Any] = {}
    results = evaluate(data.features, data.label, train, test, settings, kernel, seed, progress,
                       fitted=fitted)
    timings = dict(data.timings)
    timings["classify_s"] = time.perf_counter() - t
    model_blob = None
    if model_path is not None:
        from robofdc.persist import model_from_training, model_to_bytes
        model_blob = model_to_bytes(model_from_training(
            scenario, settings, data.observers, fitted, data.features, data.label, train,
            kernel, _config_toml(scenario, settings, gains)))

    def counts(idx):
        return {c: int(np.sum(data.label[idx] == i)) for i, c in enumerate(CLASSES)}

    train_runs = np.unique(data.run[train])
    test_runs = np.unique(data.run[test])
    metrics: dict[str, Any] = {
        "robofdc_version": __version__,
        "samples": samples, "split": split, "kernel": kernel, "seed": seed,
        "classes": list(CLASSES),
        "features": list(FEATURE_NAMES),
        "dataset": {
            "runs": len(data.design.specs),
            "runs_per_class": np.bincount(data.design.run_class, minlength=4).tolist(),
            "train_runs": int(train_runs.size), "test_runs": int(test_runs.size),
            "runs_in_both": int(np.intersect1d(train_runs, test_runs).size),
            "train_samples": int(train.size), "test_samples": int(test.size),
            "train_per_class": counts(train), "test_per_class": counts(test),
            "window_ticks": data.design.window, "hop_ticks": data.design.hop,
            "dt_s": data.design.dt, "run_duration_s": data.design.n_steps * data.design.dt,
            "mean_run_duration_s": float(data.design.run_steps.mean()) * data.design.dt,
            "labels": settings.labels,
            "min_fault_ticks": settings.fault_ticks(1.0 / data.design.dt),
        },
        "observers": results,
        "paper_table3_percent": PAPER_TABLE3,
        "config": as_dict({"diagnosis": settings}),
        "timings_s": timings,
    }
    if out_dir is not None:
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise bad("--out", "a directory", str(out))
        t = time.perf_counter()
        toml = _config_toml(scenario, settings, gains)
        created = not out.exists()
        try:
            _write_outputs(out, data, results, metrics, settings, toml, samples, seed, test,
                           timings, t, t_all, model_path, model_blob)
        except BaseException:
            if created and out.is_dir() and not any(out.iterdir()):
                out.rmdir()  # atomic_outputs removed the temporaries; drop our empty dir
            raise
    else:
        timings["total_s"] = time.perf_counter() - t_all
        if model_blob is not None:
            with atomic_outputs() as outs:
                outs.path(model_path).write_bytes(model_blob)
    return metrics


def _write_outputs(out: Path, data: Dataset, results: Mapping[str, Any], metrics: dict,
                   settings: DiagnosisSettings, toml: str, samples: int, seed: int,
                   test: np.ndarray, timings: dict, t: float, t_all: float,
                   model_path: str | Path | None = None, model_blob: bytes | None = None
                   ) -> None:
    """Write every output of :func:`run_diagnosis` into ``out``, all or nothing."""
    with atomic_outputs() as outs:
        if model_blob is not None:
            outs.path(model_path).write_bytes(model_blob)
        if settings.save_dataset:
            cols: dict[str, np.ndarray] = {
                "run": data.run.astype(np.int32), "t_start_s": data.start * data.design.dt,
                "label": data.label, "class": np.asarray(CLASSES)[data.label],
                "fault_joint": data.fault_joint}
            for name, X in data.features.items():
                for k, f in enumerate(FEATURE_NAMES):
                    cols[f"{name}.{f}"] = X[:, k]
            write_table(outs.path(out / "dataset.parquet"), cols, {
                "robofdc.version": __version__, "robofdc.config": toml,
                "robofdc.dataset": json.dumps({
                    "samples": samples, "seed": seed, "window_s": settings.window_s,
                    "window_ticks": data.design.window, "hop_ticks": data.design.hop,
                    "dt_s": data.design.dt, "classes": list(CLASSES),
                    "units": {"E_pos": "rad^2", "E_tau": "(N*m)^2", "t_start_s": "s"}})})
        if settings.figures:
            for name in data.features:
                _fig_residuals(data.examples, name, outs.path(out / f"residuals_{name}.png"),
                               data.design.dt)
            _fig_energies({k: v[test] for k, v in data.features.items()}, data.label[test],
                          outs.path(out / "energies.png"))
            _fig_confusion(results, outs.path(out / "confusion.png"))
        timings["write_s"] = time.perf_counter() - t
        timings["total_s"] = time.perf_counter() - t_all
        outs.path(out / "config.toml").write_text(toml)
        outs.path(out / "table3.txt").write_text(format_table3(metrics) + "\n")
        outs.path(out / "metrics.json").write_text(json.dumps(metrics, indent=1))
