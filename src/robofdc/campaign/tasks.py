"""One campaign task: a design point -> simulated runs -> observers -> metrics -> one shard.

A task is a pure function of the campaign, the point index and the *setup* (the
torque network, the detector calibration and the classifiers, computed once per
campaign by :func:`prepare_setup` and stored in ``DIR/setup``). It writes
``DIR/shards/point-NNNNNN.parquet`` under a temporary name (``.point-NNNNNN.parquet.*.tmp``)
and renames it into place with :func:`os.replace`, so a shard either exists complete or
not at all.

Shard layout: one row per (run, observer); columns :data:`PARAM_COLUMNS` (the point's
effective scenario parameters, the same in every row), the run's reference
(``ref_amplitude_scale1..6``, ``ref_frequency_scale1..6``, ``ref_phase_deg1..6``: 1, 1
and ``phase_deg`` unless ``[trajectory] variation = "per-run"``), identification (``point``,
``run``, ``observer``, ``seed``), the detection metrics of
:class:`robofdc.detection.RunMetrics`, the magnitude errors, the classifier's window
counts, and the ROC score histograms (list columns). The Parquet key/value metadata
holds ``robofdc.design_hash`` and the point's swept values as JSON.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from robofdc.campaign.design import Campaign, point_scenario
from robofdc.detection import (Calibration, calibrate, magnitude_error, run_metrics,
                               window_energies, window_labels)
from robofdc.faults import CLASSES, FaultSpec
from robofdc.seeds import sub_seed
from robofdc.trajectory import REFERENCE_UNITS

#: Effective scenario parameters recorded in every shard row, with units.
PARAM_COLUMNS: dict[str, str] = {
    "noise_position_deg": "deg", "noise_torque_Nm": "N*m", "noise_scale": "-",
    "fault_kind": "-", "fault_joint": "-", "fault_scale": "-", "actuator_Nm": "N*m",
    "sensor_deg": "deg", "onset_s": "s", "mass_scale": "-", "inertia_scale": "-",
    "model_friction": "-",
}
SHARDS = "shards"
SETUP = "setup"


def point_params(sc, values) -> dict:
    """The effective scenario parameters of a point (:data:`PARAM_COLUMNS` but the fault
    kind and joint), from its scenario ``sc`` and its swept ``values``."""
    f = sc.fault
    return {"noise_position_deg": float(sc.noise.position_deg[0]),
            "noise_torque_Nm": float(sc.noise.torque_Nm[0]),
            "noise_scale": float(values.get("noise_scale", 1.0)),
            "fault_scale": float(values.get("fault_scale", 1.0)),
            "actuator_Nm": float(f.actuator_Nm), "sensor_deg": float(f.sensor_deg),
            "onset_s": float(f.onset_s), "mass_scale": float(sc.model.mass_scale),
            "inertia_scale": float(sc.model.inertia_scale),
            "model_friction": bool(sc.model.friction)}


def shard_path(out_dir: str | Path, index: int) -> Path:
    """Final path of point ``index``'s shard."""
    return Path(out_dir) / SHARDS / f"point-{index:06d}.parquet"


def _atomic_write_bytes(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


# --- simulation ------------------------------------------------------------------------

def simulate_specs(scenario, specs, seed: int):
    """Closed-loop runs of ``specs`` (one per run) under ``scenario``; SimResult."""
    from robofdc.control import baseline_controller
    from robofdc.identify.nominal import scenario_models
    from robofdc.sim import simulate_scenario
    plant, nominal = scenario_models(scenario, baseline_controller)
    traj = scenario.trajectory
    traj.check_limits(plant.q_min, plant.q_max, family=traj.variation == "per-run")
    specs = list(specs)
    # robofdc.sim.simulate starts a batch of ONE run from a read-only broadcast view:
    # simulate two copies and keep run 0, whose noise (and, with [trajectory] variation =
    # "per-run", reference) does not depend on the batch size.
    pad = len(specs) == 1
    res = simulate_scenario(scenario, specs * 2 if pad else specs, seed, plant,
                            baseline_controller(scenario, nominal))
    if pad:
        res = res.select(slice(0, 1))
    return res, nominal


# --- setup: network, calibration, classifiers --------------------------------------------

class Setup(NamedTuple):
    """What every task shares, loaded from ``DIR/setup``.

    Attributes
    ----------
    network : TorqueNetwork or None
        The NHVSO/ANHVSO torque network.
    calibration : dict of str -> Calibration
    classifiers : dict of str -> Pipeline (empty when the classifier is off)
    """

    network: Any
    calibration: dict
    classifiers: dict


def _ticks(campaign: Campaign) -> tuple[int, int, int, int]:
    sim = campaign.sections["simulation"]
    window, hop, warm = campaign.sections["diagnosis"].ticks(sim.rate_hz)
    settle = int(round(campaign.settings.settle_s * sim.rate_hz))
    return window, hop, warm, settle


def _bank(campaign: Campaign, nominal, network):
    from robofdc.observers import observer_bank
    return observer_bank(nominal, network, campaign.sections["observers"])


def prepare_setup(campaign: Campaign, out_dir: str | Path, say=lambda msg: None) -> dict:
    """Compute (or reuse) the network, calibration and classifiers in ``DIR/setup``.

    Each artefact is written atomically and reused when present, so an interrupted
    setup resumes where it stopped and gives the same artefacts.

    Returns
    -------
    dict
        Seconds per stage (0 for reused artefacts).
    """
    from robofdc.observers import TorqueNetwork, train_torque_network
    from robofdc.sim import run_observer
    setup = Path(out_dir) / SETUP
    setup.mkdir(parents=True, exist_ok=True)
    st = campaign.settings
    base = campaign.base
    dt = base.simulation.dt
    timings: dict[str, float] = {}

    net_path = setup / "network.npz"
    network = None
    t = time.perf_counter()
    if st.nn == "train":
        if net_path.exists():
            network = TorqueNetwork.load(net_path)
        else:
            say(f"training the torque network on {st.nn_train_runs} fault-free runs")
            specs = [FaultSpec(kind="none", onset_s=0.0)] * st.nn_train_runs
            res, nominal = simulate_specs(base, specs, sub_seed(st.seed, 2))
            network = train_torque_network(nominal, res.y, res.tau_meas, dt,
                                           hidden=st.nn_hidden, max_iter=st.nn_max_iter,
                                           seed=sub_seed(st.seed, 2) % (2**32))
            _atomic_write_bytes(net_path, lambda fh: np.savez(fh, **{
                f: getattr(network, f) for f in TorqueNetwork.__dataclass_fields__}))
    timings["network_s"] = time.perf_counter() - t

    cal_path = setup / "calibration.npz"
    t = time.perf_counter()
    if not cal_path.exists():
        say(f"calibrating the detectors on {st.calibration_runs} fault-free runs")
        window, hop, warm, _ = _ticks(campaign)
        specs = [FaultSpec(kind="none", onset_s=0.0)] * st.calibration_runs
        res, nominal = simulate_specs(base, specs, sub_seed(st.seed, 1))
        arrays = {}
        for name, obs in _bank(campaign, nominal, network).items():
            out = run_observer(obs, res.y, res.tau_meas, dt)
            w = window_energies(out.position_residual, out.torque_residual, window, hop, warm)
            c = calibrate(w.energy, st.detector_quantile)
            arrays[f"{name}.reference"] = c.reference
            arrays[f"{name}.threshold"] = np.array([c.threshold, c.quantile])
        _atomic_write_bytes(cal_path, lambda fh: np.savez(fh, **arrays))
    timings["calibration_s"] = time.perf_counter() - t

    t = time.perf_counter()
    if st.classifier and not (setup / "classifier.done").exists():
        _train_classifiers(campaign, setup, network, say)
    timings["classifier_s"] = time.perf_counter() - t
    return timings


def _classifier_settings(campaign: Campaign):
    import dataclasses
    # the campaign scores every window after the onset (robofdc.detection.window_labels),
    # so its classifier learns post-onset windows; its runs move as the campaign's do
    per_run = campaign.base.trajectory.variation == "per-run"
    return dataclasses.replace(campaign.sections["diagnosis"], labels="post-onset",
                               motion="varied" if per_run else "fixed",
                               min_runs_per_class=2,
                               nn_train_runs=1, baselines=(), save_dataset=False,
                               figures=False)


def _train_classifiers(campaign: Campaign, setup: Path, network, say) -> None:
    import warnings

    import skops.io as sio
    from sklearn.exceptions import ConvergenceWarning

    from robofdc.classify import make_svm
    from robofdc.diagnosis import generate_dataset
    st = campaign.settings
    settings = _classifier_settings(campaign)
    say(f"training the classifiers on {st.classifier_samples} base-scenario windows")
    data = generate_dataset(campaign.base, settings, st.classifier_samples,
                            sub_seed(st.seed, 3),
                            observer_factory=lambda nominal, y, tau, dt: _bank(
                                campaign, nominal, network), extras=False)
    for name, X in data.features.items():
        model = make_svm("linear", C=settings.C, loss=settings.loss, seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            model.fit(X.astype(float), data.label)
        blob = sio.dumps(model)
        _atomic_write_bytes(setup / f"classifier-{name}.skops", lambda fh: fh.write(blob))
    _atomic_write_bytes(setup / "classifier.done", lambda fh: fh.write(b"ok\n"))


def load_classifier(path: str | Path):
    """A classifier stored by the campaign (skops, no pickle), with explicit trusted types.

    skops' default-trusted types plus :data:`robofdc.persist.TRUSTED_TYPES` are
    loaded; anything else is refused (:func:`robofdc.persist.load_classifier_bytes`,
    the check model files go through).

    Raises
    ------
    ConfigError
        When the file holds any other type (it is then not loaded at all), or is not
        a readable skops file.
    """
    from robofdc.persist import load_classifier_bytes
    return load_classifier_bytes(Path(path).read_bytes(), str(path))


#: Setups loaded by this process, by (directory, design hash): a worker loads once.
_SETUPS: dict[tuple[str, str], Setup] = {}


def _load_setup(out_dir: str, campaign: Campaign) -> Setup:
    from robofdc.observers import TorqueNetwork
    setup = Path(out_dir) / SETUP
    network = None
    if campaign.settings.nn == "train":
        network = TorqueNetwork.load(setup / "network.npz")
    cal = {}
    with np.load(setup / "calibration.npz", allow_pickle=False) as data:
        for key in data.files:
            if key.endswith(".reference"):
                name = key[:-len(".reference")]
                thr, q = data[f"{name}.threshold"]
                cal[name] = Calibration(data[key], float(thr), float(q))
    clfs = {}
    if campaign.settings.classifier:
        for name in cal:
            clfs[name] = load_classifier(setup / f"classifier-{name}.skops")
    return Setup(network, cal, clfs)


def load_setup(campaign: Campaign, out_dir: str | Path) -> Setup:
    """The setup of ``DIR`` (cached per process: a worker loads it once per campaign).

    Observers are built per point: their nominal model follows the point's mismatch.
    """
    key = (str(Path(out_dir).resolve()), campaign.design_hash)
    if key not in _SETUPS:
        if len(_SETUPS) >= 4:
            _SETUPS.clear()
        _SETUPS[key] = _load_setup(key[0], campaign)
    return _SETUPS[key]


# --- the task -----------------------------------------------------------------------------

def point_table(campaign: Campaign, index: int, setup: Setup) -> pa.Table:
    """Simulate point ``index``, run the observers and build its shard table."""
    from robofdc.sim import run_observer
    point = campaign.points[index]
    sc = point_scenario(campaign, point)
    sim = sc.simulation
    dt = sim.dt
    window, hop, warm, settle = _ticks(campaign)
    n = sim.runs
    res, nominal = simulate_specs(sc, [sc.fault] * n, sim.seed)
    bank = _bank(campaign, nominal, setup.network)
    f = sc.fault
    faulty = np.full(n, f.kind != "none")
    onset_tick = np.full(n, int(np.ceil(f.onset_s * sim.rate_hz - 1e-9)), dtype=np.int64)
    joint = np.full(n, f.joint[0] if f.kind != "none" else 0, dtype=np.int64)
    act = np.full(n, f.actuator_Nm if f.kind in ("actuator", "actuator-sensor") else 0.0)
    kind_idx = CLASSES.index("normal" if f.kind == "none" else f.kind)

    cols: dict[str, list] = {}

    def add(name: str, values) -> None:
        cols.setdefault(name, []).extend(list(values))

    params = {**point_params(sc, point.values), "fault_kind": f.kind,
              "fault_joint": int(joint[0])}
    ref_cols = {k: v.astype(float).tolist() for k, v in res.references.columns().items()}
    for name, obs in bank.items():
        out = run_observer(obs, res.y, res.tau_meas, dt)
        finite = np.all(np.isfinite(out.position_residual), axis=(1, 2)) & \
            np.all(np.isfinite(out.torque_residual), axis=(1, 2)) & \
            np.all(np.isfinite(out.fault), axis=(1, 2))
        pr = np.nan_to_num(out.position_residual, nan=0.0, posinf=0.0, neginf=0.0)
        tr = np.nan_to_num(out.torque_residual, nan=0.0, posinf=0.0, neginf=0.0)
        w = window_energies(pr, tr, window, hop, warm)
        m = run_metrics(w, setup.calibration[name], onset_tick, faulty, dt, settle)
        err, corr = magnitude_error(out.fault, np.where(act != 0, joint, 0), act,
                                    onset_tick, warm, settle)
        add("point", [index] * n)
        add("run", range(n))
        add("observer", [name] * n)
        add("seed", [sim.seed] * n)
        for k, v in params.items():
            add(k, [v] * n)
        for k, v in ref_cols.items():
            add(k, v)
        add("finite", finite)
        add("detected", m.detected)
        add("delay_s", m.delay_s)
        add("false_alarm_fraction", m.false_alarm_fraction)
        add("false_alarms_per_s", m.false_alarms_per_s)
        add("normal_windows", m.normal_windows)
        add("fault_windows", m.fault_windows)
        add("isolated_joint", m.isolated_joint)
        add("magnitude_error_Nm", err)
        add("magnitude_error_bias_corrected_Nm", corr)
        add("hist_normal", [h.tolist() for h in m.hist_normal])
        add("hist_fault", [h.tolist() for h in m.hist_fault])
        lab = window_labels(w.start, window, onset_tick, faulty)
        clf = setup.classifiers.get(name)
        for what in ("normal", "fault"):
            add(f"clf_{what}_windows", [0] * n if clf is None else
                [int(np.sum(lab[r] == (what == "fault"))) for r in range(n)])
        if clf is None:
            add("clf_normal_correct", [0] * n)
            add("clf_fault_correct", [0] * n)
        else:
            X = w.energy.reshape(-1, w.energy.shape[-1]).astype(np.float32).astype(float)
            pred = clf.predict(X).reshape(n, -1)
            add("clf_normal_correct", [int(np.sum((lab[r] == 0) & (pred[r] == 0)))
                                       for r in range(n)])
            add("clf_fault_correct", [int(np.sum((lab[r] == 1) & (pred[r] == kind_idx)))
                                      for r in range(n)])
    table = pa.table(cols)
    meta = {"robofdc.design_hash": campaign.design_hash,
            "robofdc.point": json.dumps({"index": index, "seed": point.seed,
                                         "values": point.values}, sort_keys=True),
            "robofdc.units": json.dumps({**PARAM_COLUMNS, **REFERENCE_UNITS, "delay_s": "s",
                                         "false_alarms_per_s": "1/s",
                                         "magnitude_error_Nm": "N*m"})}
    return table.replace_schema_metadata(meta)


def run_point(campaign: Campaign, out_dir: str, index: int) -> dict:
    """Dask task: compute point ``index`` and write its shard atomically.

    Returns
    -------
    dict
        ``{"index", "rows", "nonfinite_runs", "seconds"}``.
    """
    t = time.perf_counter()
    setup = load_setup(campaign, out_dir)
    table = point_table(campaign, index, setup)
    _atomic_write_bytes(shard_path(out_dir, index),
                        lambda fh: pq.write_table(table, fh, compression="zstd"))
    finite = np.asarray(table.column("finite").to_pylist(), dtype=bool)
    return {"index": index, "rows": table.num_rows, "nonfinite_runs": int((~finite).sum()),
            "seconds": time.perf_counter() - t}
