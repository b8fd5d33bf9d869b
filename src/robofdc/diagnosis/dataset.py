"""Data-set generation of the diagnosis: simulate the designed runs, run the observers,
compute every window's residual energies.

Pipeline of :func:`generate_dataset`: train the NHVSO/ANHVSO torque network on
``nn_train_runs`` separate fault-free runs (their own noise and, with ``motion =
"varied"``, their own reference draws; never the diagnosis runs) -> simulate the
designed runs (:func:`robofdc.diagnosis.design.design_runs`) in chunks of
``chunk_runs`` (:func:`robofdc.diagnosis.shards.compute_chunk`, in this process or one
Dask task per chunk), each run on its own reference (numba-batched closed loop, baseline
computed-torque PID) -> run each observer offline on the recorded ``(y, tau_meas)``
-> residual energies of the kept windows (paper Eq. 23, :mod:`robofdc.features`);
beside them the observers' quality on separate runs (:mod:`robofdc.diagnosis.quality`)
and, on the same runs and windows, the classical baseline's statistics
(:mod:`robofdc.detection.momentum`, :mod:`robofdc.diagnosis.classical`).

The on-disk form is ``dataset.parquet`` (:func:`dataset_columns`, :func:`dataset_metadata`,
:func:`read_dataset`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.cluster import dask_client
from robofdc.diagnosis.design import REFERENCE_SEED_KEY, RunDesign, design_runs
from robofdc.diagnosis.quality import simulate_quality
from robofdc.diagnosis.settings import OBSERVERS, DiagnosisSettings, config_toml
from robofdc.diagnosis.shards import (ChunkJob, ChunkRows, ChunkShared, chunk_jobs,
                                      compute_chunk, example_runs, present_shards, read_shard,
                                      run_chunks, shard_key)
from robofdc.errors import bad
from robofdc.faults import CLASSES, FaultSpec
from robofdc.features import feature_names
from robofdc.identify.nominal import identified_nominal
from robofdc.scenario import Scenario, build_models
from robofdc.seeds import sub_seed
from robofdc.trajectory import REFERENCE_UNITS
from robofdc.window_features import block_names, feature_set_label, parse_feature_set

#: Fault kinds of the figure runs (:func:`example_runs`), in the order of :data:`CLASSES`.
FAULT_KINDS_ORDER = ("none", "actuator", "sensor", "actuator-sensor")
#: ``sub_seed(seed, NETWORK_SEED_KEY)`` seeds the noise and references of the network's runs.
NETWORK_SEED_KEY = 4
#: Share of the network's fault-free runs held out to decide per joint whether the
#: network is used (:func:`~robofdc.observers.train_torque_network`'s ``validation``).
NETWORK_VALIDATION = 0.2
#: ``(nominal, y, tau, dt) -> {name: Observer}``: the observers of a data set, built
#: from fault-free runs (see :func:`default_observers`).
ObserverFactory = Callable[[Any, np.ndarray, np.ndarray, float], Mapping[str, Any]]
#: ``(nominal, y, tau, dt) -> Observer``: one observer added beside the others
#: (``extra_observers`` of :func:`generate_dataset`), built from the same fault-free runs.
ObserverBuilder = Callable[[Any, np.ndarray, np.ndarray, float], Any]


def default_observers(nominal, y: np.ndarray, tau: np.ndarray, dt: float, gains=None, *,
                      max_samples: int | None = None) -> dict[str, Any]:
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
    max_samples : int, optional
        Network training samples (``[diagnosis] nn_train_samples``; see
        :func:`~robofdc.observers.train_torque_network`).
    """
    from robofdc.observers import ObserverGains, observer_bank, train_torque_network
    net = train_torque_network(nominal, y, tau, dt, max_samples=max_samples,
                               validation=NETWORK_VALIDATION)
    return dict(observer_bank(nominal, net, gains if gains is not None else ObserverGains()))


class Dataset(NamedTuple):
    """Features of every observer for the designed windows.

    Attributes
    ----------
    features : dict of str -> ndarray of shape (n_samples, 2 n_joints), float32
        Residual energies per observer (columns
        :func:`~robofdc.features.feature_names`).
    label, run, start : ndarray of shape (n_samples,)
    fault_joint : ndarray of shape (n_samples,), int8
        Faulty joint of the sample's run (0 for normal samples).
    design : RunDesign
    examples : dict
        Residual series of the figure runs, per observer (see :func:`example_runs`).
    timings : dict of str -> float
        Seconds spent per stage.
    observers : dict of str -> Observer
        The observers the features come from (what :mod:`robofdc.persist` saves).
    classical : dict
        The classical baseline's window statistics (:mod:`robofdc.diagnosis.classical`),
        same windows as ``features``: ``"torque"`` (N*m) and ``"step"`` (rad), ndarray
        of shape (n_samples, n_joints), float32; ``"settings"``: its gain, velocity
        cut-off, torque tail (ticks) and whether the network is in its model.
    quality : dict
        ``{"observers": {name: {key: per joint}}, "design": {...}}``
        (:mod:`robofdc.diagnosis.quality`).
    nominal : dict
        Where the observers' and controller's nominal model came from: ``source``
        (``[model] source``) and, for ``"identified"``, ``identification``
        (:func:`robofdc.identify.identify_runs`'s metrics, on the first
        ``[model] identify_runs`` network-training runs).
    observable : ndarray of shape (n_samples,), bool
        Whether the sample's fault could be seen, from the plant's true state
        (:func:`robofdc.diagnosis.design.observable_windows`); True for normal samples.
    extra_features : dict of str -> ndarray of shape (n_samples, n_columns), float32
        The other columns of Table 3: ``<OBSERVER><suffix>`` for every further
        ``[diagnosis] feature_sets`` entry (:mod:`robofdc.window_features`) and
        ``<OBSERVER>@plant<suffix>`` for the ``oracle`` observers, built on the plant.
    models : dict
        ``plant`` (RobotModel) and ``controller`` of the runs (on the nominal model the
        observers use), for further runs such as :mod:`robofdc.diagnosis.detectability`.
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
    classical: dict | None = None
    quality: dict | None = None
    nominal: dict | None = None
    observable: np.ndarray | None = None
    extra_features: dict | None = None
    models: dict | None = None

    @property
    def n_joints(self) -> int:
        """The robot's joint count (half the feature columns)."""
        return next(iter(self.features.values())).shape[1] // 2


def generate_dataset(scenario: Scenario, settings: DiagnosisSettings, samples: int, seed: int,
                     *, observer_factory: ObserverFactory | None = None, gains=None,
                     progress: Callable[[str], None] | None = None,
                     extras: bool = True,
                     extra_observers: Mapping[str, ObserverBuilder] | None = None,
                     scheduler: str | None = None, out_dir: str | Path | None = None
                     ) -> Dataset:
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
    extras : bool
        Also the quality runs and the classical baseline's statistics (``Dataset.quality``,
        ``Dataset.classical``; None without them).
    extra_observers : dict of str -> callable, optional
        Your observers, scored beside the factory's: name -> ``(nominal, y, tau, dt) ->
        Observer`` (:class:`robofdc.sim.Observer`), called once with the same fault-free
        runs as the factory (``y`` rad, ``tau`` N*m, shape (n_runs, n_steps, n_joints)).
        A name the factory already uses is refused (``ConfigError``).
    scheduler : str, optional
        Compute the chunks on a Dask cluster (a scheduler address or ``local:N``,
        :mod:`robofdc.cluster`), each writing its shard into ``out_dir/shards``
        (:mod:`robofdc.diagnosis.shards`): a rerun reuses the shards of the same
        configuration, seed and samples. Default: in this process. The data set is the
        same either way.
    out_dir : path, optional
        Where the shards go (needed with ``scheduler``).

    Returns
    -------
    Dataset
    """
    t0 = time.perf_counter()
    design = design_runs(scenario, settings, samples, seed)
    jobs = chunk_jobs(design, settings, fixed=settings.motion != "varied")
    args = (scenario, settings, samples, seed, design, jobs, t0, observer_factory, gains,
            progress, extras, extra_observers)
    if scheduler is None:
        return _generate(*args, None)
    if out_dir is None:
        raise bad("scheduler", "an output directory for the shards (out_dir)", scheduler)
    toml = config_toml(scenario, settings, gains)
    keys = {job.index: shard_key(toml, seed, samples, job.index) for job in jobs}
    # a directory of another data set is refused, and a wrong address fails, before any run
    missing = len(present_shards(out_dir, keys)) < len(jobs)
    with dask_client(scheduler) if missing else nullcontext() as client:
        return _generate(*args, (client, out_dir, keys))


def _generate(scenario: Scenario, settings: DiagnosisSettings, samples: int, seed: int,
              design: RunDesign, jobs: list[ChunkJob], t0: float, observer_factory, gains,
              progress, extras: bool, extra_observers, cluster: tuple | None) -> Dataset:
    """:func:`generate_dataset` once the design is cut into chunks; ``cluster``:
    ``(client or None, out_dir, shard keys)`` to compute them as shards."""
    from robofdc.control import baseline_controller  # numba kernels: loaded when needed
    from robofdc.detection.momentum import MomentumSettings
    from robofdc.sim import Observer, simulate_scenario

    say = progress or (lambda msg: None)
    timings: dict[str, float] = {}
    plant, nominal = build_models(scenario)
    varied = settings.motion == "varied"
    traj = scenario.trajectory
    traj.check_limits(plant.q_min, plant.q_max, family=varied)
    controller = baseline_controller(scenario, nominal)
    dt = design.dt

    # Fault-free training runs of the network: their own noise seed and reference draws
    # (the same family as the data set's runs, other members), not in the data.
    t = time.perf_counter()
    train_specs = [FaultSpec(kind="none", onset_s=0.0)] * settings.nn_train_runs
    train_seed = sub_seed(seed, NETWORK_SEED_KEY)
    tr = simulate_scenario(scenario, train_specs, train_seed, plant, controller,
                           references=traj.draw(train_seed, len(train_specs)) if varied
                           else traj)
    timings["nn_train_sim_s"] = time.perf_counter() - t
    nominal_info: dict = {"source": scenario.model.source}
    if scenario.model.source == "identified":
        # a deployed diagnosis starts from an identified model: fitted on the first of
        # the network's fault-free training runs (never a data-set run), then the
        # network learns what identification leaves
        t = time.perf_counter()
        k = min(scenario.model.identify_runs, len(train_specs))
        nominal, nominal_info["identification"] = identified_nominal(
            plant, nominal, tr.y[:k], tr.tau_meas[:k], dt)
        controller = baseline_controller(scenario, nominal)
        timings["identify_s"] = time.perf_counter() - t
    t = time.perf_counter()
    if observer_factory is None:
        observers = default_observers(nominal, tr.y, tr.tau_meas, dt, gains,
                                      max_samples=settings.nn_train_samples)
    else:
        observers = dict(observer_factory(nominal, tr.y, tr.tau_meas, dt))
    for name, build in (extra_observers or {}).items():
        if not isinstance(name, str) or not name or name in observers:
            raise bad("extra_observers", f"new names (not {', '.join(observers)})", name)
        obs = build(nominal, tr.y, tr.tau_meas, dt)
        if not isinstance(obs, Observer):
            raise bad(f"extra_observers[{name!r}]", "an Observer (name, init, output, step)",
                      type(obs).__name__)
        observers[name] = obs
    oracle = {}
    if settings.oracle:  # the ceiling of model knowledge: the same observers on the plant
        bank = default_observers(plant, tr.y, tr.tau_meas, dt, gains,
                                 max_samples=settings.nn_train_samples)
        oracle = {f"{name}@plant": bank[name] for name in settings.oracle}
    del tr
    timings["nn_train_s"] = time.perf_counter() - t
    names = list(observers)
    t = time.perf_counter()
    quality = (simulate_quality(scenario, settings, observers, plant, controller, seed)
               if extras else None)
    timings["quality_s"] = time.perf_counter() - t
    say(f"observers ready ({', '.join(names)}); simulating {len(design.specs)} runs")
    # the classical baseline: the nominal model with the network the NHVSO has (if any)
    network = getattr(observers.get("NHVSO"), "network", None)
    mom = MomentumSettings()
    tail = settings.fault_ticks(scenario.simulation.rate_hz)

    # Figure runs: the scenario's [fault] joint and magnitudes, onset mid-range, on the
    # base reference whatever the motion (so that the figures compare like with like).
    onset_fig = 0.5 * (settings.onset_min_s + settings.onset_max_s)
    example_specs = tuple(replace(scenario.fault, kind=k, onset_s=onset_fig)
                          for k in FAULT_KINDS_ORDER)
    n = design.run.shape[0]
    n_joints = plant.n_joints
    sets = [parse_feature_set("feature_sets", f) for f in settings.feature_sets]
    if any("momentum" in b for b in sets) and not extras:
        raise bad("feature_sets", "no momentum block without the classical statistics "
                  "(extras)", list(settings.feature_sets))
    # the further Table 3 columns of each observer: every feature set but the paper's
    # energies (already in feats), which the oracle observers have as a column too
    extra_sets = {name: [b for b in sets if name in oracle or b != ("energy",)]
                  for name in {**observers, **oracle}}
    feats = {name: np.empty((n, 2 * n_joints), dtype=np.float32) for name in names}
    classical = {k: np.empty((n, n_joints), dtype=np.float32) for k in ("torque", "step")}
    extra = {f"{name}{feature_set_label(b)}": np.empty(
        (n, sum(len(block_names(k, n_joints)) for k in b)), dtype=np.float32)
        for name, bs in extra_sets.items() for b in bs}
    observable = np.ones(n, dtype=bool)
    shared = ChunkShared(scenario, settings, seed, plant, nominal, controller, observers,
                         oracle, extra_sets, network, mom, extras, example_specs,
                         design.n_steps, design.window, tail, dt)
    stage = dict.fromkeys(("simulate_s", "observers_features_s", "classical_s", "examples_s"),
                          0.0)
    ex_rows = None

    def place(job: ChunkJob, rows: ChunkRows) -> None:
        rs = slice(job.row0, job.row1)
        for arrays, got in ((feats, rows.features), (extra, rows.extra),
                            (classical, rows.classical or {})):
            for key, X in got.items():
                arrays[key][rs] = X
        observable[rs] = rows.observable

    if cluster is None:  # in-process: chunk after chunk, the same chunk function
        for job in jobs:
            rows = compute_chunk(shared, job)
            place(job, rows)
            ex_rows = rows.examples if job.index == 0 else ex_rows
            for key in stage:
                stage[key] += rows.timings[key]
            say(f"runs {job.r1}/{len(design.specs)}")
    else:  # on a cluster: each chunk a task writing its shard, then the shards gathered
        client, out_dir, keys = cluster
        ran = run_chunks(shared, jobs, out_dir, keys, client, say)
        stage = {key: ran[key] for key in stage}
        timings["chunks_wall_s"] = ran["chunks_wall_s"]
        t = time.perf_counter()
        for job in jobs:
            rows = read_shard(out_dir, job, shared)
            place(job, rows)
            ex_rows = rows.examples if job.index == 0 else ex_rows
        timings["gather_s"] = time.perf_counter() - t
    timings["simulate_s"] = stage["simulate_s"]
    timings["observers_features_s"] = stage["observers_features_s"]
    timings["classical_s"] = stage["classical_s"]
    examples = ex_rows
    examples["onset_s"] = onset_fig
    timings["examples_s"] = stage["examples_s"]
    run_joint = np.asarray([0 if s.kind == "none" else s.joint[0] for s in design.specs],
                           dtype=np.int8)
    fault_joint = np.where(design.label > 0, run_joint[design.run], 0).astype(np.int8)
    timings["dataset_s"] = time.perf_counter() - t0
    say("data set stages (s): " + ", ".join(f"{k[:-2]} {v:.1f}" for k, v in timings.items()))
    for name, f in {**feats, **extra}.items():
        if not np.all(np.isfinite(f)):
            raise FloatingPointError(f"observer {name} produced non-finite residuals")
    return Dataset(feats, design.label, design.run, design.start, fault_joint, design,
                   examples, timings, observers,
                   {**classical, "settings": {
                       "gain_per_s": mom.gain_per_s, "velocity_cutoff_hz": mom.velocity_cutoff_hz,
                       "step_fit_ticks": mom.step_fit_ticks, "torque_tail_ticks": tail,
                       "network": network is not None}} if extras else None,
                   {"observers": quality[0], "design": quality[1]} if extras else None,
                   nominal_info, observable, extra,
                   {"plant": plant, "controller": controller})


def dataset_columns(data: Dataset) -> dict[str, np.ndarray]:
    """The columns of ``dataset.parquet``: one row per sample, rows sorted by run.

    ``run``, ``t_start_s`` (window start, s), ``label``, ``class``, ``fault_joint`` (0
    for normal samples), the run's reference ``ref_amplitude_scale1..6``,
    ``ref_frequency_scale1..6`` (factors on ``[trajectory]`` ``amplitude_deg``,
    ``frequency_hz``) and ``ref_phase_deg1..6`` (deg; float32; with ``motion = "fixed"``
    1, 1 and ``phase_deg``), ``observable`` (:func:`robofdc.diagnosis.design.observable_windows`), then
    ``<OBSERVER>.E_pos1 .. <OBSERVER>.E_tau6`` (float32, rad^2 and (N*m)^2) for every
    observer and Table 3 column (``<OBSERVER>+level.E_pos1 .. L_tau6`` and so on,
    :func:`robofdc.window_features.block_names`), then the classical baseline's statistics
    ``classical.torque1..6`` (N*m) and ``classical.step1..6`` (rad; float32).
    """
    cols: dict[str, np.ndarray] = {
        "run": data.run.astype(np.int32), "t_start_s": data.start * data.design.dt,
        "label": data.label, "class": np.asarray(CLASSES)[data.label],
        "fault_joint": data.fault_joint}
    if data.design.references is not None:
        for name, per_run in data.design.references.columns().items():
            cols[name] = per_run.astype(np.float32)[data.run]
    if data.observable is not None:
        cols["observable"] = data.observable
    n = data.n_joints
    for name, X in {**data.features, **(data.extra_features or {})}.items():
        blocks = ["energy"] + (name.split("+")[1:] if "+" in name else [])
        names = [c for b in blocks for c in block_names(b, n)]
        for k, f in enumerate(names):
            cols[f"{name}.{f}"] = X[:, k]
    for stat in ("torque", "step"):
        X = (data.classical or {}).get(stat)
        for j in range(0 if X is None else X.shape[1]):
            cols[f"classical.{stat}{j + 1}"] = X[:, j]
    return cols


def dataset_metadata(data: Dataset, settings: DiagnosisSettings, config_toml: str,
                     samples: int, seed: int) -> dict[str, str]:
    """The schema metadata of ``dataset.parquet``: ``robofdc.version``,
    ``robofdc.config`` (the complete TOML of the run) and ``robofdc.dataset`` (JSON:
    samples, seed, window and hop, tick period, classes, motion, units)."""
    from robofdc import __version__
    return {"robofdc.version": __version__, "robofdc.config": config_toml,
            "robofdc.dataset": json.dumps({
                "samples": samples, "seed": seed, "window_s": settings.window_s,
                "window_ticks": data.design.window, "hop_ticks": data.design.hop,
                "dt_s": data.design.dt, "classes": list(CLASSES), "motion": settings.motion,
                "units": {"E_pos": "rad^2", "E_tau": "(N*m)^2", "t_start_s": "s",
                          "classical.torque": "N*m", "classical.step": "rad",
                          **REFERENCE_UNITS}})}


def motion_summary(scenario: Scenario, settings: DiagnosisSettings, design: RunDesign,
                   seed: int) -> dict:
    """What ``metrics.json`` records of the runs' references (its ``dataset.motion``).

    ``motion``; the base reference (``[trajectory]`` amplitudes, deg, frequencies, Hz,
    phases and offsets, deg); for varied motion the family (``amplitude_scale``,
    ``frequency_scale``, ``random_phase``), the seeds of the data-set runs' and the
    network runs' draws, and the range of the factors drawn for the data set.
    """
    tr = scenario.trajectory
    out: dict[str, Any] = {
        "motion": settings.motion,
        "base": {"amplitude_deg": list(tr.amplitude_deg), "frequency_hz": list(tr.frequency_hz),
                 "phase_deg": list(tr.phase_deg), "offset_deg": list(tr.offset_deg)}}
    if settings.motion == "varied":
        refs = design.references
        out.update({
            "amplitude_scale": list(tr.amplitude_scale),
            "frequency_scale": list(tr.frequency_scale), "random_phase": tr.random_phase,
            "reference_seed": sub_seed(seed, REFERENCE_SEED_KEY),
            "network_reference_seed": sub_seed(seed, NETWORK_SEED_KEY),
            "drawn_amplitude_scale": [float(refs.amplitude_scale.min()),
                                      float(refs.amplitude_scale.max())],
            "drawn_frequency_scale": [float(refs.frequency_scale.min()),
                                      float(refs.frequency_scale.max())]})
    return out


def read_dataset(path: str | Path) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Features, labels and runs of a saved ``dataset.parquet`` (:func:`dataset_columns`).

    Returns
    -------
    features : dict of str -> ndarray of shape (n_samples, 2 n_joints)
        Per observer of :data:`~robofdc.diagnosis.settings.OBSERVERS` whose ``2 n``
        columns ``E_pos1..n``, ``E_tau1..n`` are all present.
    label : ndarray of shape (n_samples,), int8
    run : ndarray of shape (n_samples,), int64
    """
    import pyarrow.parquet as pq
    table = pq.read_table(path)
    names = set(table.column_names)
    label = table.column("label").to_numpy().astype(np.int8)
    run = table.column("run").to_numpy().astype(np.int64)
    feats = {}
    n_joints = sum(1 for c in names if c.startswith(f"{OBSERVERS[0]}.E_pos"))
    for obs in OBSERVERS:
        cols = [f"{obs}.{f}" for f in feature_names(n_joints or 6)]
        if all(c in names for c in cols):
            feats[obs] = np.stack([table.column(c).to_numpy() for c in cols], axis=1)
    return feats, label, run
