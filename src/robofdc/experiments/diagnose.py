"""``robofdc diagnose``: the paper's fault-diagnosis experiment (Sec. 3.2, 4.1-4.2).

:func:`run_diagnosis` runs the stages of :mod:`robofdc.diagnosis` -- generate the
data set, split it, train and score the classifiers -- and writes every output
together: ``metrics.json``, ``table3.txt``, ``config.toml``, ``dataset.parquet``,
the figures (Figs. 3-7) and, on request, the model file (:mod:`robofdc.persist`).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robofdc import __version__
from robofdc.config import as_dict
from robofdc.diagnosis import (PAPER_TABLE3, QUICK_SAMPLES, SPLITS, Dataset, DiagnosisSettings,
                               ObserverBuilder, ObserverFactory, beside_svm, check_kernels,
                               check_samples, check_time_base, config_toml, dataset_columns,
                               dataset_metadata, evaluate, format_table3, generate_dataset,
                               motion_summary, split_indices, split_summary,
                               with_momentum_features, write_figures)
from robofdc.cluster import local_workers
from robofdc.diagnosis.detectability import detectability, detectability_figure
from robofdc.errors import bad
from robofdc.faults import CLASSES
from robofdc.features import feature_names
from robofdc.io import atomic_outputs, new_directory, write_table
from robofdc.params import check_choice, check_int
from robofdc.provenance import provenance
from robofdc.scenario import Scenario


def run_diagnosis(scenario: Scenario, settings: DiagnosisSettings, *, samples: int = QUICK_SAMPLES,
                  split: str = "run", kernel: str | Sequence[str] | None = None, seed: int = 0,
                  out_dir: str | Path | None = None, progress: Callable[[str], None] | None = None,
                  observer_factory: ObserverFactory | None = None, gains=None,
                  model_path: str | Path | None = None,
                  extra_observers: Mapping[str, ObserverBuilder] | None = None,
                  scheduler: str | None = None) -> dict:
    """The whole diagnosis experiment; returns the metrics written to ``metrics.json``.

    Parameters
    ----------
    scenario : Scenario
        Robot, time base, noise, model mismatch, fault magnitudes, reference.
    settings : DiagnosisSettings
    samples : int
        Total samples (windows), a multiple of 4; 2,000,000 is paper scale.
    split : {"run", "random"}
        Train/test split (see :func:`robofdc.diagnosis.split_indices`).
    kernel : {"linear", "rbf"} or a list of them, optional
        SVM kernel(s) trained and scored; default ``settings.kernels``. The first is
        the headline (``metrics["observers"][name]["accuracy"]``, Fig. 7, the saved
        model); every kernel's scores are under ``["kernels"][kernel]``.
    seed : int
    out_dir : path, optional
        Where ``metrics.json``, ``table3.txt``, ``dataset.parquet`` and the figures go,
        committed together (atomically) at the end; nothing if a stage fails.
    progress : callable, optional
        Called with one-line status messages.
    observer_factory : callable, optional
        Replaces the paper's observers (tests); see :func:`robofdc.diagnosis.generate_dataset`.
    extra_observers : dict of str -> callable, optional
        Your observers, scored beside the paper's (one more column of Table 3): name ->
        ``(nominal, y, tau, dt) -> Observer``, built from the network's fault-free
        training runs (:func:`robofdc.diagnosis.generate_dataset`; the tutorial "your
        own observer" of the documentation). A model with one cannot be saved.
    gains : ObserverGains, optional
        ``[observers]``.
    model_path : path, optional
        Also save the trained pipeline (observers, network, SVMs of the training split)
        there (:mod:`robofdc.persist` format), committed with the other outputs.
    scheduler : str, optional
        Generate the data set on a Dask cluster: the address of a running scheduler or
        ``local:N`` (:mod:`robofdc.cluster`); each chunk of runs writes its shard into
        ``out_dir/shards`` (:mod:`robofdc.diagnosis.shards`), and a rerun with the same
        configuration, seed, samples and ``out_dir`` computes only the missing shards.
        Needs ``out_dir``. The networks, the SVMs and the outputs stay in this process.

    Returns
    -------
    dict
        Metrics (``docs/diagnosis.md``, "Outputs"): ``observers.<NAME>.accuracy`` and
        ``.quality``, ``classical``, ``confound``, ``provenance``.
    """
    split, samples = check_choice("--split", split, SPLITS), check_samples(samples)
    kernels = check_kernels("--kernel", settings.kernels if kernel is None else kernel,
                            settings.loss)
    settings = dataclasses.replace(settings, kernels=kernels)  # config.toml records them
    seed = check_int("--seed", seed, low=0, high=2**63 - 1)
    check_time_base(scenario, settings)
    if scheduler is not None:
        local_workers(scheduler)
        if out_dir is None:
            raise bad("--out", "a directory for the shards of --scheduler", out_dir)
        if Path(out_dir).exists() and not Path(out_dir).is_dir():
            raise bad("--out", "a directory", str(out_dir))
    t_all = time.perf_counter()
    data = generate_dataset(scenario, settings, samples, seed, observer_factory=observer_factory,
                            gains=gains, progress=progress, extra_observers=extra_observers,
                            scheduler=scheduler, out_dir=out_dir)
    train, test = split_indices(data.label, data.run, data.design.run_class, split,
                                settings.test_fraction, seed)
    t, fitted = time.perf_counter(), {}
    feats = (with_momentum_features(data.features, data.classical)
             if settings.momentum_features and data.classical else dict(data.features))
    feats.update(data.extra_features or {})
    results = evaluate(feats, data.label, train, test, settings, kernels, seed, progress,
                       fitted=fitted, observable=data.observable,
                       fault_joint=data.fault_joint)
    for name, q in (data.quality or {}).get("observers", {}).items():
        results[name]["quality"] = q
    timings = {**data.timings, "classify_s": time.perf_counter() - t}
    sweep = None
    if settings.detectability_runs and data.models:
        t = time.perf_counter()
        sweep = detectability(scenario, settings, data.observers,
                              {k: fitted[k] for k in data.features}, data.models["plant"],
                              data.models["controller"], seed,
                              runs_per_cell=settings.detectability_runs)
        timings["detectability_s"] = time.perf_counter() - t
    toml = config_toml(scenario, settings, gains)
    model_blob = None
    if model_path is not None:
        from robofdc.persist import model_from_training, model_to_bytes
        model_blob = model_to_bytes(model_from_training(
            scenario, settings, data.observers, {k: fitted[k] for k in data.features},
            data.features, data.label, train, kernels[0], toml))
    metrics: dict[str, Any] = {
        "robofdc_version": __version__, "samples": samples, "split": split,
        "kernel": kernels[0], "kernels": list(kernels), "seed": seed,
        "robot": scenario.robot.label, "nominal_model": data.nominal,
        "classes": list(CLASSES), "features": list(feature_names(data.n_joints)),
        "dataset": {**split_summary(data, train, test, settings),
                    "motion": motion_summary(scenario, settings, data.design, seed),
                    "quality_runs": (data.quality or {}).get("design")},
        "observers": results, **beside_svm(data, train, test),
        **({"detectability": sweep} if sweep is not None else {}),
        "paper_table3_percent": PAPER_TABLE3, "config": as_dict({"diagnosis": settings}),
        "timings_s": timings}
    if out_dir is None:
        timings["total_s"] = time.perf_counter() - t_all
        metrics["provenance"] = provenance()
        if model_blob is not None:
            with atomic_outputs() as outs:
                outs.path(model_path).write_bytes(model_blob)
        return metrics
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise bad("--out", "a directory", str(out))
    with new_directory(out):
        _write_outputs(out, data, metrics, settings, toml, test, t_all, model_path, model_blob)
    return metrics


def _write_outputs(out: Path, data: Dataset, metrics: dict, settings: DiagnosisSettings,
                   toml: str, test: np.ndarray, t_all: float,
                   model_path: str | Path | None = None, model_blob: bytes | None = None
                   ) -> None:
    """Write every output of :func:`run_diagnosis` into ``out``, all or nothing."""
    t, timings = time.perf_counter(), metrics["timings_s"]
    with atomic_outputs() as outs:
        if model_blob is not None:
            outs.path(model_path).write_bytes(model_blob)
        if settings.save_dataset:
            write_table(outs.path(out / "dataset.parquet"), dataset_columns(data),
                        dataset_metadata(data, settings, toml, metrics["samples"],
                                         metrics["seed"]))
        if settings.figures:
            write_figures(lambda name: outs.path(out / name), data, metrics["observers"], test)
            if "detectability" in metrics:
                detectability_figure(metrics["detectability"],
                                     outs.path(out / "detectability.png"))
        timings["write_s"] = time.perf_counter() - t
        timings["total_s"] = time.perf_counter() - t_all
        metrics["provenance"] = provenance()
        outs.path(out / "config.toml").write_text(toml)
        outs.path(out / "table3.txt").write_text(format_table3(metrics) + "\n")
        outs.path(out / "metrics.json").write_text(json.dumps(metrics, indent=1))
