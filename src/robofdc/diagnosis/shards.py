"""One chunk of the data set's runs -> its rows; the rows as Parquet shards on a Dask
cluster (``robofdc diagnose --scheduler``), resumable.

:func:`compute_chunk` is the per-chunk work of :func:`robofdc.diagnosis.generate_dataset`,
a pure function of what every chunk shares (:class:`ChunkShared`: scenario, settings,
models, observers, seed) and the chunk's slice of the design (:class:`ChunkJob`):
simulate the chunk's runs -> observable flags -> the classical baseline's statistics
-> every observer's residuals -> the kept windows' energies and further Table 3
columns. The chunk's time series live only inside the call; it returns the rows
(:class:`ChunkRows`, features only). In-process the driver calls it chunk after chunk;
with a scheduler (:func:`run_chunks`) each chunk is a Dask task that writes
``OUT/shards/chunk-NNNNN.parquet`` (temporary name, then renamed) and the driver
gathers the shards (:func:`read_shard`). Chunk 0 also carries the figure runs
(:func:`example_runs`); on a cluster their residual series go to
``OUT/shards/examples.parquet``, written before chunk 0's shard.

Each shard's Parquet metadata holds :func:`shard_key` (SHA-256 of the complete
configuration, the seed, the samples and the chunk index): a
rerun with the same ``--out`` reuses the shards whose key matches and refuses, before
computing anything, a directory holding a shard of another data set.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.diagnosis.design import RunDesign, observable_windows
from robofdc.diagnosis.settings import DiagnosisSettings
from robofdc.errors import ConfigError
from robofdc.faults import CLASSES
from robofdc.features import energy_at, residual_channels
from robofdc.io import (atomic_outputs, read_table, remove_temporaries, table_metadata,
                        write_table)
from robofdc.scenario import Scenario
from robofdc.seeds import sub_seed
from robofdc.trajectory import ReferenceBatch
from robofdc.window_features import block_names, feature_set_label, rest_flags, window_blocks

#: Sub-directory of ``--out`` holding the shards.
SHARDS = "shards"
#: The figure runs' residual series (chunk 0), beside the shards.
EXAMPLES = "examples.parquet"
#: Layout version of the shards, part of :func:`shard_key`.
SHARD_FORMAT = 1


class ChunkShared(NamedTuple):
    """What every chunk of one data set shares (sent once to each worker).

    Attributes
    ----------
    scenario : Scenario
    settings : DiagnosisSettings
    seed : int
        The data set's seed; chunk ``c`` simulates with ``sub_seed(seed, 5, c)``.
    plant, nominal : RobotModel
        The simulated robot and the model the observers and controller use.
    controller : Controller
        The runs' controller (on ``nominal``).
    observers : dict of str -> Observer
        Observers whose energies are features (and whose figure residuals are kept).
    oracle : dict of str -> Observer
        ``<OBSERVER>@plant``: further Table 3 columns only.
    extra_sets : dict of str -> list of tuple of str
        Per observer (and oracle observer), the feature sets of its further columns.
    network : TorqueNetwork or None
        The NHVSO's network, in the classical baseline's model.
    momentum : MomentumSettings
    extras : bool
        Compute the classical baseline's statistics.
    example_specs : tuple of FaultSpec
        The figure runs, simulated with chunk 0 on the base reference.
    n_steps, window, tail : int
        Ticks of a whole run, of a window, and of the classical statistics' torque tail.
    dt : float
        Tick period, s.
    """

    scenario: Scenario
    settings: DiagnosisSettings
    seed: int
    plant: Any
    nominal: Any
    controller: Any
    observers: dict
    oracle: dict
    extra_sets: dict
    network: Any
    momentum: Any
    extras: bool
    example_specs: tuple
    n_steps: int
    window: int
    tail: int
    dt: float


class ChunkJob(NamedTuple):
    """One chunk's slice of the design.

    Attributes
    ----------
    index : int
        Chunk number (0 carries the figure runs).
    r0, r1 : int
        Runs ``r0 .. r1 - 1`` of the design.
    row0, row1 : int
        Its samples: rows ``row0 .. row1 - 1`` of the data set (sorted by run).
    specs : tuple of FaultSpec
    references : ReferenceBatch or None
        The runs' references; None: the scenario's fixed reference.
    steps : int
        Ticks simulated (the longest kept window's end; the whole run for chunk 0).
    run, start, label : ndarray of shape (row1 - row0,)
        Each sample's run (relative to ``r0``), window start (tick) and label.
    """

    index: int
    r0: int
    r1: int
    row0: int
    row1: int
    specs: tuple
    references: ReferenceBatch | None
    steps: int
    run: np.ndarray
    start: np.ndarray
    label: np.ndarray


class ChunkRows(NamedTuple):
    """The rows of one chunk (features only; no time series).

    Attributes
    ----------
    features, extra : dict of str -> ndarray of shape (n_rows, n_columns), float32
        ``Dataset.features`` and ``Dataset.extra_features`` of these rows.
    classical : dict of str -> ndarray of shape (n_rows, n_joints), float32, or None
        ``"torque"`` (N*m), ``"step"`` (rad); None without ``extras``.
    observable : ndarray of shape (n_rows,), bool
    examples : dict or None
        Chunk 0: the figure runs' residuals (:func:`example_runs`); otherwise None.
    timings : dict of str -> float
        Seconds of this chunk's ``simulate_s``, ``observers_features_s``,
        ``classical_s``, ``examples_s``.
    """

    features: dict
    extra: dict
    classical: dict | None
    observable: np.ndarray
    examples: dict | None
    timings: dict


def chunk_jobs(design: RunDesign, settings: DiagnosisSettings, fixed: bool) -> list[ChunkJob]:
    """The design cut into chunks of ``settings.chunk_runs`` runs.

    A chunk without a kept window is left out, except chunk 0 (the figure runs).
    ``fixed``: the runs share the scenario's reference (``motion = "fixed"``).
    """
    n_runs = len(design.specs)
    bounds = np.searchsorted(design.run, np.arange(0, n_runs + 1))
    jobs = []
    for ci, r0 in enumerate(range(0, n_runs, settings.chunk_runs)):
        r1 = min(r0 + settings.chunk_runs, n_runs)
        row0, row1 = int(bounds[r0]), int(bounds[r1])
        if row0 == row1 and ci > 0:
            continue
        jobs.append(ChunkJob(
            ci, r0, r1, row0, row1, tuple(design.specs[r0:r1]),
            None if fixed else design.references.subset(slice(r0, r1)),
            design.n_steps if ci == 0 else int(design.run_steps[r0:r1].max()),
            design.run[row0:row1] - r0, design.start[row0:row1], design.label[row0:row1]))
    return jobs


def compute_chunk(shared: ChunkShared, job: ChunkJob) -> ChunkRows:
    """Simulate one chunk's runs and compute its rows (see the module docstring)."""
    from robofdc.detection.momentum import momentum_residual, window_statistics
    from robofdc.sim import run_observer, simulate_scenario
    s = shared
    timings = dict.fromkeys(("simulate_s", "observers_features_s", "classical_s",
                             "examples_s"), 0.0)
    t = time.perf_counter()
    traj = s.scenario.trajectory
    specs, refs, k = list(job.specs), job.references, len(job.specs)
    if job.index == 0:  # the figure runs ride along with the first chunk (one loop less)
        specs += list(s.example_specs)
        if refs is not None:
            refs = ReferenceBatch.concatenate([refs, ReferenceBatch.fixed(traj, len(s.example_specs))])
    res = simulate_scenario(s.scenario, specs, sub_seed(s.seed, 5, job.index), s.plant,
                            s.controller, job.steps, references=traj if refs is None else refs)
    examples = None
    if job.index == 0:
        ex_res, res = res.select(slice(k, None)), res.select(slice(0, k))
    timings["simulate_s"] = time.perf_counter() - t
    m, n_joints = job.row1 - job.row0, s.plant.n_joints
    local, start, window = job.run, job.start, s.window
    observable = np.ones(m, dtype=bool)
    classical = ({key: np.empty((m, n_joints), dtype=np.float32) for key in ("torque", "step")}
                 if s.extras else None)
    features, extra = {}, {}
    if m:
        observable = observable_windows(res.qd, job.specs, local, start, window, job.label,
                                        s.tail, s.dt)
        t = time.perf_counter()
        if s.extras:
            mom = momentum_residual(s.nominal, res.y, res.tau_meas, s.dt, s.momentum, s.network)
            classical["torque"][:], classical["step"][:] = window_statistics(
                mom, local, start, window, s.tail)
            del mom
        timings["classical_s"] = time.perf_counter() - t
        t = time.perf_counter()
        need_rest = any("rest" in b for bs in s.extra_sets.values() for b in bs)
        rest = rest_flags(res.y, s.dt, s.settings.rest_speed_rad_s) if need_rest else None
        for name, obs in {**s.observers, **s.oracle}.items():
            out = run_observer(obs, res.y, res.tau_meas, s.dt)
            ch = residual_channels(out.position_residual, out.torque_residual)
            energy = energy_at(ch, local, start, window)
            if name in s.observers:
                features[name] = energy
            for b in s.extra_sets[name]:
                more = tuple(key for key in b if key != "energy")
                mom_cols = (np.concatenate([classical["torque"], classical["step"]], axis=1)
                            if "momentum" in more else None)
                extra[f"{name}{feature_set_label(b)}"] = np.concatenate(
                    [energy] + ([window_blocks(more, ch, rest, local, start, window, mom_cols)]
                                if more else []), axis=1).astype(np.float32, copy=False)
            del out, ch
        timings["observers_features_s"] = time.perf_counter() - t
    else:  # no kept window (chunk 0 only): empty columns of the right widths
        features = {name: np.empty((0, 2 * n_joints), dtype=np.float32) for name in s.observers}
        extra = {f"{name}{feature_set_label(b)}": np.empty(
            (0, sum(len(block_names(key, n_joints)) for key in b)), dtype=np.float32)
            for name, bs in s.extra_sets.items() for b in bs}
    del res
    if job.index == 0:
        t = time.perf_counter()
        examples = example_runs(s.scenario, s.observers, ex_res)
        timings["examples_s"] = time.perf_counter() - t
    return ChunkRows(features, extra, classical, observable, examples, timings)


def example_runs(scenario: Scenario, observers: Mapping[str, Any], res) -> dict:
    """Residuals of the figure runs (Figs. 3-5): normal and each fault with the
    scenario's ``[fault]`` joint and magnitudes.

    ``res`` holds the four runs (:data:`~robofdc.diagnosis.FAULT_KINDS_ORDER`);
    :func:`compute_chunk` simulates them with chunk 0, with the onset at the middle of
    ``[onset_min_s, onset_max_s]``; they are not part of the data set.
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


# --- shards ----------------------------------------------------------------------------

def shard_key(config_toml: str, seed: int, samples: int, index: int) -> str:
    """SHA-256 (hex) identifying chunk ``index`` of one data set: the complete
    configuration (TOML: scenario, ``[observers]``, ``[diagnosis]``), the seed, the
    samples and :data:`SHARD_FORMAT`. Observers passed as functions
    (``observer_factory``, ``extra_observers``) are not in it: give those a new ``--out``."""
    doc = {"format": SHARD_FORMAT, "config": config_toml, "seed": int(seed),
           "samples": int(samples), "chunk": int(index)}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def shard_path(out_dir: str | Path, index: int) -> Path:
    """Final path of chunk ``index``'s shard: ``OUT/shards/chunk-NNNNN.parquet``."""
    return Path(out_dir) / SHARDS / f"chunk-{index:05d}.parquet"


def write_shard(out_dir: str | Path, job: ChunkJob, rows: ChunkRows, key: str) -> None:
    """Write one chunk's rows as its shard (and chunk 0's figure runs), atomically.

    Columns ``features/<NAME>/<k>`` and ``extra/<NAME>/<k>`` (float32, the k-th column
    of the array), ``classical/torque|step/<k>`` and ``observable``; metadata
    ``robofdc.shard_key``, ``robofdc.chunk`` (JSON: index, row0, row1).
    """
    cols: dict[str, np.ndarray] = {}
    for group, arrays in (("features", rows.features), ("extra", rows.extra),
                          ("classical", rows.classical or {})):
        for name, X in arrays.items():
            for k in range(X.shape[1]):
                cols[f"{group}/{name}/{k}"] = X[:, k]
    cols["observable"] = rows.observable
    meta = {"robofdc.shard_key": key,
            "robofdc.chunk": json.dumps({"index": job.index, "row0": job.row0, "row1": job.row1})}
    if rows.examples is not None:  # first, so that chunk 0's shard means both are there
        ex = rows.examples
        ecols = {"t": np.asarray(ex["t"])}
        for name in ex:
            if isinstance(ex[name], dict):
                for c, (pos, tau) in ex[name].items():
                    ecols[f"{name}/{c}/position"], ecols[f"{name}/{c}/torque"] = pos, tau
        with atomic_outputs() as outs:
            write_table(outs.path(Path(out_dir) / SHARDS / EXAMPLES), ecols,
                        {"robofdc.shard_key": key, "robofdc.joint": str(ex["joint"])})
    if not cols or not len(rows.observable):  # an empty table has no row count: keep one
        cols = {"observable": rows.observable}
    with atomic_outputs() as outs:
        write_table(outs.path(shard_path(out_dir, job.index)), cols, meta)


def _arrays(cols: Mapping[str, np.ndarray], group: str, n: int) -> dict:
    names: dict[str, list] = {}
    for c in cols:
        g, rest = c.split("/", 1) if "/" in c else (c, "")
        if g == group:
            name, k = rest.rsplit("/", 1)
            names.setdefault(name, []).append((int(k), c))
    return {name: np.stack([np.asarray(cols[c], dtype=np.float32) for _, c in sorted(ks)],
                           axis=1).reshape(n, len(ks)) for name, ks in names.items()}


def read_shard(out_dir: str | Path, job: ChunkJob, shared: ChunkShared) -> ChunkRows:
    """The rows of chunk ``job`` from its shard (and chunk 0's figure runs)."""
    cols, _ = read_table(shard_path(out_dir, job.index))
    n = job.row1 - job.row0
    observable = np.asarray(cols["observable"], dtype=bool)
    if observable.shape != (n,):
        raise ValueError(f"shard of chunk {job.index}: {observable.shape[0]} rows, not {n}")
    features, extra = _arrays(cols, "features", n), _arrays(cols, "extra", n)
    classical = _arrays(cols, "classical", n) if shared.extras else None
    examples = None
    if job.index == 0:
        ecols, meta = read_table(Path(out_dir) / SHARDS / EXAMPLES)
        examples = {"t": ecols["t"], "joint": int(meta["robofdc.joint"]), "onset_s": None}
        for name in shared.observers:
            examples[name] = {c: (ecols[f"{name}/{c}/position"], ecols[f"{name}/{c}/torque"])
                              for c in CLASSES}
    return ChunkRows(features, extra, classical, observable, examples, {})


def _key_of(path: Path) -> str | None:
    """The shard key stored in ``path``, or None when it cannot be read."""
    return table_metadata(path, "robofdc.shard_key")


def present_shards(out_dir: str | Path, keys: Mapping[int, str]) -> set[int]:
    """Chunks of ``keys`` (index -> :func:`shard_key`) whose complete shard is in
    ``OUT/shards``.

    Temporaries of interrupted writes (``.*.tmp*``) and unreadable files are removed;
    a readable shard or figure-run file with another key is refused (``ConfigError``
    naming ``--out``) before anything is computed.
    """
    d = Path(out_dir) / SHARDS
    if not d.is_dir():
        return set()
    remove_temporaries(d)
    valid = set(keys.values())
    present = set()
    for p in sorted(d.iterdir()):
        if not (p.name.startswith("chunk-") or p.name == EXAMPLES) or p.suffix != ".parquet":
            continue
        key = _key_of(p)
        if key is None:
            p.unlink(missing_ok=True)
        elif key not in valid:
            raise ConfigError(
                f"--out: {p} holds a shard of another data set (configuration, seed or "
                f"samples differ); use another --out, or delete {d} to compute anew")
    for index, key in keys.items():
        path = shard_path(out_dir, index)
        if path.exists() and _key_of(path) == key and (
                index != 0 or (d / EXAMPLES).exists()):
            present.add(index)
    return present


def _run_chunk_task(shared: ChunkShared, job: ChunkJob, out_dir: str, key: str) -> dict:
    """A worker's task: one chunk -> its shard; returns the chunk's timings."""
    rows = compute_chunk(shared, job)
    write_shard(out_dir, job, rows, key)
    return rows.timings


def run_chunks(shared: ChunkShared, jobs: Sequence[ChunkJob], out_dir: str | Path,
               keys: Mapping[int, str], client,
               progress: Callable[[str], None] | None = None) -> dict:
    """Compute the chunks whose shard is missing on a Dask cluster; their shards are
    in ``OUT/shards`` on return.

    Parameters
    ----------
    shared : ChunkShared
    jobs : list of ChunkJob
    out_dir : path
        ``--out``; the workers must see it at the same path.
    keys : dict of int -> str
        :func:`shard_key` of each job's index.
    client : dask.distributed.Client or None
        The cluster's client (:func:`robofdc.cluster.dask_client`); None when no shard
        was missing at the start.
    progress : callable, optional

    Returns
    -------
    dict
        Seconds summed over the chunks computed now (``simulate_s``,
        ``observers_features_s``, ``classical_s``, ``examples_s``, worker time), and
        ``chunks_wall_s`` (the task phase), ``chunks``,
        ``chunks_reused``, ``chunks_computed``.
    """
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    out = Path(out_dir).resolve()
    present = present_shards(out, keys)
    todo = [job for job in jobs if job.index not in present]
    say(f"{len(jobs)} chunks: {len(jobs) - len(todo)} shards present, {len(todo)} to compute")
    summary = dict.fromkeys(("simulate_s", "observers_features_s", "classical_s",
                             "examples_s"), 0.0)
    if todo:
        from dask.distributed import as_completed
        if client is None:
            raise RuntimeError(f"shards of {out / SHARDS} went missing while this run used "
                               "them; rerun the same command")
        (out / SHARDS).mkdir(parents=True, exist_ok=True)
        failed = []
        [sh] = client.scatter([shared], broadcast=True)
        tag = keys[jobs[0].index][:12]
        futures = {client.submit(_run_chunk_task, sh, job, str(out), keys[job.index],
                                 key=f"robofdc-diagnose-{tag}-{job.index:05d}",
                                 pure=False): job.index for job in todo}
        for done, fut in enumerate(as_completed(futures), 1):
            try:
                for k, v in fut.result().items():
                    summary[k] += v
            except Exception as exc:  # noqa: BLE001 - the other chunks go on
                failed.append((futures[fut], exc))
            fut.release()
            if done % max(1, len(todo) // 20) == 0 or done == len(todo):
                say(f"chunks {done}/{len(todo)}")
        if failed:
            index, exc = min(failed, key=lambda f: f[0])
            raise RuntimeError(f"{len(failed)} of {len(todo)} chunks failed (chunk {index}: "
                               f"{exc.__class__.__name__}: {exc}); rerun the same command "
                               "to compute the missing shards") from exc
    return {**summary, "chunks_wall_s": time.perf_counter() - t0, "chunks": len(jobs),
            "chunks_reused": len(jobs) - len(todo), "chunks_computed": len(todo)}
