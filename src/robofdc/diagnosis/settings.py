"""``[diagnosis]`` settings of ``robofdc diagnose``, its configuration schema and checks.

:class:`DiagnosisSettings` holds the data-set design (window, hop, warm-up, onset
range, labels, fault joints), the split and the classifiers; ``docs/diagnosis.md``
gives the reason for every default. :func:`check_samples` and
:func:`check_time_base` refuse, before any simulation, a sample count or a time base
the design cannot meet; :func:`check_references` a reference (family) outside the
joint limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from robofdc.classify import BASELINES, KERNELS, LOSSES
from robofdc.config import SCENARIO_SECTIONS, to_toml
from robofdc.errors import bad
from robofdc.faults import CLASSES, MAX_FAULT_JOINT
from robofdc.params import (check_bool, check_choice, check_int, check_real, param,
                            set_field)
from robofdc.scenario import Scenario
from robofdc.window_features import parse_feature_set

#: Observers compared, in the order of the paper's discussion.
OBSERVERS: tuple[str, ...] = ("VSO", "HVSO", "NHVSO", "ANHVSO")
#: Splits.
SPLITS: tuple[str, ...] = ("run", "random")
#: Which windows of a fault run carry its fault label (``[diagnosis] labels``).
LABELLINGS: tuple[str, ...] = ("onset", "post-onset")
#: Which reference each run follows (``[diagnosis] motion``).
MOTIONS: tuple[str, ...] = ("varied", "fixed")
#: Which normal candidates the normal samples come from (``[diagnosis] normal_windows``).
NORMAL_WINDOWS: tuple[str, ...] = ("all", "time-matched")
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
    motion: str = param("varied", "-", "varied: each run (data set and network training) "
                        "draws its own reference from the [trajectory] family "
                        "(amplitude_scale, frequency_scale, random_phase) | fixed: every "
                        "run follows the [trajectory] reference itself")
    fault_joints: tuple[int, ...] = param((1, 2, 3, 4, 5, 6), "-",
                                          "joints a fault is drawn on, uniformly, 1..n "
                                          "(other robots: all their joints)")
    fault_windows_per_run: int = param(0, "-", "at most this many of a fault run's fault "
                                       "windows become candidates, drawn at random (0: all; "
                                       "onset labels give 201 at the defaults): fewer windows "
                                       "per run spread a class's samples over more runs")
    normal_windows: str = param("all", "-", "which normal candidates the normal samples "
                                "are drawn from: all (uniformly) | time-matched (weighted so "
                                "that their start times have the fault windows' distribution: "
                                "the start time then says nothing about normal vs fault)")
    min_runs_per_class: int = param(8, "-", "fewest runs per class (so that a split by run "
                                    "has several runs per class on each side)")
    random_sign: bool = param(True, "-", "draw each fault's sign at random (else positive)")
    fault_size_max: float = param(1.0, "-", "each fault run's magnitudes are the [fault] "
                                  "ones times a factor drawn log-uniformly in [1, this] "
                                  "(1: the paper's single size; e.g. 25: 0.2-5 N*m and "
                                  "0.015-0.375 deg)")
    test_fraction: float = param(0.25, "-", "share of the samples in the test set (paper: 0.25)")
    C: float = param(1.0, "-", "SVM slack penalty (Eq. 25)")
    loss: str = param("squared_hinge", "-", "SVM slack loss: squared_hinge (L2, fast) | hinge (L1, Eq. 25)")
    kernels: tuple[str, ...] = param(("linear",), "-", "SVM kernels trained and scored, in "
                                     "order: linear | rbf (Gaussian); the first is the "
                                     "headline of Table 3, Fig. 7 and the saved model; "
                                     "--kernel overrides")
    rbf_components: int = param(200, "-", "Nystroem landmarks of the Gaussian SVM (one map "
                                "shared by its six binary machines; its features take 4 "
                                "bytes x training samples x components)")
    rbf_gamma: float = param(0.0, "-", "Gaussian width on standardised log energies; 0 = 1/12")
    baselines: tuple[str, ...] = param(("knn", "cart", "mlp"), "-",
                                       "baseline classifiers: knn | cart | mlp (empty: none)")
    baseline_train_samples: int = param(100_000, "-",
                                        "training samples of each baseline, stratified "
                                        "random subset of the training set; 0 = all")
    baseline_test_samples: int = param(100_000, "-",
                                       "baselines scored on a stratified subset of the test "
                                       "set of this size (0: all): k-NN prediction grows "
                                       "with test x train samples")
    knn_neighbors: int = param(5, "-", "k of the k-NN baseline")
    nn_train_runs: int = param(256, "-", "fault-free runs the NHVSO/ANHVSO network is trained "
                               "on (each with its own reference when motion = \"varied\")")
    nn_train_samples: int = param(10_000, "-", "network training samples: the runs' ticks "
                                  "thinned to about this many (before augmentation)")
    chunk_runs: int = param(128, "-", "runs simulated together (memory ~ 1.5 MB per run-second)")
    momentum_features: bool = param(False, "-", "also score each observer on its energies "
                                    "plus the classical window statistics (persistent "
                                    "momentum residual, position step): columns "
                                    "<OBSERVER>+momentum of Table 3")
    feature_sets: tuple[str, ...] = param(
        ("energy",), "-", "feature sets scored per observer, each its own Table 3 column "
        "<OBSERVER><suffix>: 'energy' (the paper's, Eq. 23) or 'energy+' joined with level "
        "(squared window mean of each torque residual), contrast (the preceding window's "
        "energies), rest (share of the window each joint rests, from the measurement), "
        "momentum (the classical statistics); robofdc.window_features")
    rest_speed_rad_s: float = param(0.02, "rad/s", "a joint whose measured speed (10 ms "
                                    "central difference) is below this is judged at rest "
                                    "(the rest feature block)")
    oracle: tuple[str, ...] = param((), "-", "observers also built on the plant itself "
                                    "(nominal = plant, network trained on the same runs): "
                                    "columns <NAME>@plant, the ceiling of model knowledge")
    detectability_runs: int = param(4, "-", "runs per faulty joint and actuator fault size "
                                    "(0.05-5 N*m) of the detectability sweep scored by the "
                                    "trained SVMs (robofdc.diagnosis.detectability); 0: none")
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
        set_field(self, "motion", check_choice("motion", self.motion, MOTIONS))
        joints = self.fault_joints
        if isinstance(joints, int) and not isinstance(joints, bool):
            joints = (joints,)
        if isinstance(joints, str) or not hasattr(joints, "__len__") or len(joints) == 0:
            raise bad("fault_joints", "a non-empty list of joint numbers 1..n", self.fault_joints)
        set_field(self, "fault_joints", tuple(check_int("fault_joints", j, low=1,
                                                        high=MAX_FAULT_JOINT) for j in joints))
        set_field(self, "fault_windows_per_run", check_int(
            "fault_windows_per_run", self.fault_windows_per_run, low=0))
        set_field(self, "normal_windows", check_choice("normal_windows", self.normal_windows,
                                                       NORMAL_WINDOWS))
        set_field(self, "min_runs_per_class", check_int("min_runs_per_class",
                                                        self.min_runs_per_class, low=2))
        set_field(self, "random_sign", check_bool("random_sign", self.random_sign))
        set_field(self, "fault_size_max", check_real("fault_size_max", self.fault_size_max,
                                                     low=1.0, high=1e4))
        set_field(self, "test_fraction", check_real("test_fraction", self.test_fraction,
                                                    low=0.0, low_open=True, high=0.9))
        set_field(self, "C", check_real("C", self.C, low=0.0, low_open=True, high=1e6))
        set_field(self, "loss", check_choice("loss", self.loss, LOSSES))
        set_field(self, "kernels", check_kernels("kernels", self.kernels, self.loss))
        set_field(self, "rbf_components", check_int("rbf_components", self.rbf_components,
                                                    low=1, high=100_000))
        set_field(self, "rbf_gamma", check_real("rbf_gamma", self.rbf_gamma, low=0.0))
        names = self.baselines
        if isinstance(names, str):
            names = (names,)
        set_field(self, "baselines", tuple(check_choice("baselines", b, BASELINES) for b in names))
        set_field(self, "baseline_train_samples", check_int(
            "baseline_train_samples", self.baseline_train_samples, low=0))
        set_field(self, "baseline_test_samples", check_int(
            "baseline_test_samples", self.baseline_test_samples, low=0))
        set_field(self, "knn_neighbors", check_int("knn_neighbors", self.knn_neighbors, low=1))
        set_field(self, "nn_train_runs", check_int("nn_train_runs", self.nn_train_runs,
                                                   low=1, high=100_000))
        set_field(self, "nn_train_samples", check_int("nn_train_samples", self.nn_train_samples,
                                                      low=10, high=10_000_000))
        set_field(self, "chunk_runs", check_int("chunk_runs", self.chunk_runs, low=1,
                                                high=100_000))
        set_field(self, "momentum_features", check_bool("momentum_features",
                                                        self.momentum_features))
        sets = (self.feature_sets,) if isinstance(self.feature_sets, str) else self.feature_sets
        if not isinstance(sets, (list, tuple)) or not sets:
            raise bad("feature_sets", "a non-empty list such as [\"energy\", "
                      "\"energy+level+rest\"]", self.feature_sets)
        parsed = [parse_feature_set("feature_sets", f) for f in sets]
        if len(set(parsed)) != len(parsed):
            raise bad("feature_sets", "each feature set once", list(sets))
        set_field(self, "feature_sets", tuple("+".join(b) for b in parsed))
        set_field(self, "rest_speed_rad_s", check_real("rest_speed_rad_s", self.rest_speed_rad_s,
                                                       low=0.0, low_open=True, high=1e3))
        names = (self.oracle,) if isinstance(self.oracle, str) else self.oracle
        if not isinstance(names, (list, tuple)):
            raise bad("oracle", f"a list of observer names ({', '.join(OBSERVERS)})", self.oracle)
        oracle = tuple(check_choice("oracle", o, OBSERVERS) for o in names)
        if len(set(oracle)) != len(oracle):
            raise bad("oracle", "each observer once", list(names))
        set_field(self, "oracle", oracle)
        set_field(self, "detectability_runs", check_int("detectability_runs",
                                                        self.detectability_runs, low=0,
                                                        high=10_000))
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


def check_kernels(name: str, kernels: Any, loss: str = "squared_hinge") -> tuple[str, ...]:
    """SVM kernels to evaluate: a non-empty list of distinct names of
    :data:`~robofdc.classify.KERNELS` (a string is one kernel, a comma-separated string
    several); ``rbf`` needs the squared hinge ``loss``."""
    if isinstance(kernels, str):
        kernels = [k.strip() for k in kernels.split(",")]
    if not isinstance(kernels, (list, tuple)) or len(kernels) == 0:
        raise bad(name, f"a non-empty list of {' | '.join(KERNELS)}", kernels)
    out = tuple(check_choice(name, k, KERNELS) for k in kernels)
    if len(set(out)) != len(out):
        raise bad(name, "each kernel once", list(kernels))
    if "rbf" in out and loss != "squared_hinge":
        raise bad("loss", "squared_hinge with the rbf kernel (its Newton solver needs a "
                  "differentiable loss)", loss)
    return out


#: Sections this module adds to the configuration schema.
CONFIG_SECTIONS: dict[str, type] = {"diagnosis": DiagnosisSettings}


def config_schema() -> dict[str, type]:
    """The sections ``robofdc diagnose`` accepts: scenario, observer gains, diagnosis."""
    from robofdc.observers import CONFIG_SECTIONS as OBSERVER_SECTIONS  # numba: load late
    return {**SCENARIO_SECTIONS, **OBSERVER_SECTIONS, **CONFIG_SECTIONS}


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


def check_references(scenario: Scenario, settings: DiagnosisSettings, *,
                     per_run_elsewhere: bool = False) -> None:
    """Refuse, before any simulation, references that leave the plant's joint limits.

    The ``[trajectory]`` reference always; its family's largest member
    (``amplitude_scale``) where it is drawn from: with ``motion = "varied"``, and with
    ``per_run_elsewhere`` (``robofdc reproduce``, whose other stages follow
    ``[trajectory] variation``) also with ``variation = "per-run"``.
    """
    from robofdc.scenario import build_models  # Pinocchio: loaded when needed
    family = settings.motion == "varied" or (per_run_elsewhere and
                                             scenario.trajectory.variation == "per-run")
    plant, _ = build_models(scenario)
    scenario.trajectory.check_limits(plant.q_min, plant.q_max, family=family)
    n = plant.n_joints
    if max(settings.fault_joints) > n:
        raise bad("diagnosis.fault_joints", f"joint numbers 1..{n} (robot "
                  f"{scenario.robot.label})", list(settings.fault_joints))


def config_toml(scenario: Scenario, settings: DiagnosisSettings, gains=None) -> str:
    """The complete configuration of a diagnosis run as TOML: the scenario's sections,
    ``[observers]`` (when ``gains`` is given) and ``[diagnosis]``."""
    sections: dict[str, Any] = {name: getattr(scenario, name) for name in SCENARIO_SECTIONS}
    if gains is not None:
        sections["observers"] = gains
    sections["diagnosis"] = settings
    return to_toml(sections)
