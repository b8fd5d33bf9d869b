"""``robofdc reproduce``: the paper's whole pipeline, end to end, and its report.

Stages (each one timed; a progress bar on stderr for every long one)::

    simulate  (Fig. 2)       normal vs faulty closed-loop run
    diagnosis (Figs. 3-7)    simulation -> VSO/HVSO/NHVSO/ANHVSO -> residual energies
                             -> SVM + baselines (Table 3), split by run; the same data
                             set is scored again with the other split (SVM only)
    control   (Figs. 8-11)   VSC, BVSC, FBVSC, MFBVSC, AMFBVSC under the three faults,
                             with the ANHVSO (and the network the diagnosis trained)
    detection (beyond)       detection delay, false alarms, isolation, fault estimate
                             (:func:`robofdc.detection.detection_experiment`)
    report                   metrics.json, report.html, figures/, config.toml
                             (comparison with the paper: :mod:`robofdc.report.compare`)

Outputs of ``reproduce(out_dir)``::

    out_dir/report.html          self-contained (figures embedded, inline CSS)
    out_dir/metrics.json         every number of the report; ``run_info`` holds what
                                 differs between identical runs (wall times, dates and
                                 the provenance block of :mod:`robofdc.provenance`:
                                 versions, commit, peak memory)
    out_dir/figures/fig02_*.png .. fig11_*.png (+ extra_*.png: HVSO, observer quality)
    out_dir/config.toml          the complete configuration used (all sections)
    out_dir/dataset.parquet      the diagnosis data set (when [diagnosis] save_dataset)
    out_dir/diagnosis/, control/ the stages' own outputs

Everything is built in a temporary sibling directory ``.<name>.partial-*`` and renamed
to ``out_dir`` at the very end, so an interrupted or failed run leaves no half-written
report, and a previous report at ``out_dir`` is replaced only by a complete one.
Left-over ``.<name>.partial-*`` directories of killed runs are removed by the next run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from robofdc.errors import bad
from robofdc.io import commit_directory as _commit_dir
from robofdc.io import remove_stale_directories as _clean_stale
from robofdc.provenance import jsonable, peak_rss_mib, provenance, split_timings

#: Names of the figures of the report, paper figure -> file name in ``figures/``.
FIGURE_FILES: dict[str, str] = {
    "fig02": "fig02_normal_vs_faulty.png",
    "fig03": "fig03_residuals_VSO.png",
    "fig04": "fig04_residuals_NHVSO.png",
    "fig05": "fig05_residuals_ANHVSO.png",
    "extra_hvso": "extra_residuals_HVSO.png",
    "fig06": "fig06_residual_energies.png", "detectability": "extra_detectability.png",
    "fig07": "fig07_confusion_matrices.png", "quality": "extra_observer_quality.png",
    "fig08": "fig08_position_tracking.png",
    "fig09": "fig09_actuator_position_difference.png",
    "fig10": "fig10_sensor_position_difference.png",
    "fig11": "fig11_actuator-sensor_position_difference.png",
}
#: Where each figure comes from: stage output file -> report figure.
_STAGE_FIGURES: dict[str, tuple[str, str]] = {
    "fig03": ("diagnosis", "residuals_VSO.png"),
    "fig04": ("diagnosis", "residuals_NHVSO.png"),
    "fig05": ("diagnosis", "residuals_ANHVSO.png"),
    "extra_hvso": ("diagnosis", "residuals_HVSO.png"),
    "fig06": ("diagnosis", "energies.png"), "detectability": ("diagnosis", "detectability.png"),
    "fig07": ("diagnosis", "confusion.png"), "quality": ("diagnosis", "quality.png"),
    **{k: ("control", FIGURE_FILES[k]) for k in ("fig08", "fig09", "fig10", "fig11")},
}
@dataclass(frozen=True)
class ScalePlan:
    """What one scale runs.

    Attributes
    ----------
    name : str
    samples : int
        Diagnosis samples (windows) in all, a multiple of 4 (paper: 2,000,000).
    split : {"run", "random"}
        Split of the headline Table 3 (the other split is scored too, SVM only).
    kernel : {"linear", "rbf"} or None
        SVM kernel; None (default): ``[diagnosis] kernels`` (every kernel there is
        scored in Table 3; the other split scores the first).
    other_split : bool
        Also score the data set with the other split.
    control_duration_s : float or None
        Simulated time of each control run, s (None: ``[simulation] duration_s``).
    detection_joints : tuple of int or None
        Joints of the detection stage's fault runs (None: ``[diagnosis] fault_joints``).
    detection_calibration_runs : int
        Fault-free runs that calibrate the detector.
    overrides : dict
        Section -> key -> value applied *under* the user's configuration (a key the
        configuration file sets wins).
    """

    name: str
    samples: int
    split: str = "run"
    kernel: str | None = None
    other_split: bool = True
    control_duration_s: float | None = None
    detection_joints: tuple[int, ...] | None = None
    detection_calibration_runs: int = 4
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


def _scales() -> dict[str, ScalePlan]:
    from robofdc.diagnosis import PAPER_SAMPLES
    return {
        # `make run`: 10,000 samples from 364 runs (25 fault windows per fault run: ~23
        # test runs per class), normal windows at the fault windows' times, the network on
        # 64 runs of 2,500 samples, CART, the ANHVSO oracle; `--scale paper` runs them all
        "quick": ScalePlan("quick", 10_000, overrides={"diagnosis": {
            "nn_train_runs": 64, "nn_train_samples": 2500, "baselines": ["cart"],
            "fault_windows_per_run": 25, "normal_windows": "time-matched", "oracle": ["ANHVSO"]}}),
        # the paper's data-set size (1.5 M train / 0.5 M test)
        "paper": ScalePlan("paper", PAPER_SAMPLES),
        # a few seconds of work, for tests and smoke checks only (not a result)
        "smoke": ScalePlan("smoke", 800, detection_joints=(2,), detection_calibration_runs=2,
                           overrides={
            "simulation": {"duration_s": 1.5}, "model": {"source": "scaled"},
            "diagnosis": {"onset_min_s": 0.9, "onset_max_s": 1.2, "min_runs_per_class": 2,
                          "nn_train_runs": 2, "baselines": ["cart"],
                          "baseline_train_samples": 0, "chunk_runs": 16},
            "fault": {"onset_s": 0.9},
        }),
    }


#: Scale names accepted by :func:`reproduce` and the CLI.
SCALES: tuple[str, ...] = ("quick", "paper", "smoke")


def scale_plan(scale: str | ScalePlan) -> ScalePlan:
    """The :class:`ScalePlan` of a scale name (or the plan itself)."""
    if isinstance(scale, ScalePlan):
        return scale
    plans = _scales()
    if scale not in plans:
        raise bad("--scale", f"one of {list(plans)}", scale)
    return plans[scale]


def config_schema() -> dict[str, type]:
    """Every section ``robofdc reproduce`` accepts: scenario, observers, diagnosis, control."""
    from robofdc import diagnosis
    from robofdc.config import SCENARIO_SECTIONS
    from robofdc.experiments import control as ctl_exp
    from robofdc.observers import CONFIG_SECTIONS as OBS_SECTIONS
    return {**SCENARIO_SECTIONS, **OBS_SECTIONS, **diagnosis.CONFIG_SECTIONS,
            **ctl_exp.CONFIG_SECTIONS}


def load_config(config: str | Path | None, plan: ScalePlan, seed: int,
                overrides: Mapping[str, Mapping[str, Any]] | None = None):
    """Scenario and sections: defaults (the robot's) < scale plan < configuration file <
    ``seed`` and ``overrides`` (section -> keys: ``--robot``'s, ``--model``'s)."""
    from robofdc.config import override, read_toml, scenario_from_doc
    doc: dict[str, Any] = read_toml(config) if config is not None else {}
    for sec, values in plan.overrides.items():
        doc[sec] = {**values, **(doc[sec] if isinstance(doc.get(sec), Mapping) else {})}
    for sec, values in {"simulation": {"seed": seed}, **(overrides or {})}.items():
        override(doc, sec, values)
    return scenario_from_doc(doc, config_schema())


# --- progress ---------------------------------------------------------------------------

class _Progress:
    """tqdm bars and one-line stage messages on stderr (or nothing)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None

    def say(self, msg: str) -> None:
        if self.enabled:
            self.close()
            sys.stderr.write(f"reproduce: {msg}\n")
            sys.stderr.flush()

    def open(self, total: int, desc: str, unit: str) -> None:
        self.close()
        if self.enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr,
                            dynamic_ncols=True, mininterval=0.5)

    def update_to(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(max(0, n - self.bar.n))

    def total(self, total: int) -> None:
        if self.bar is not None and self.bar.total != total:
            self.bar.total = total
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


# --- stages -----------------------------------------------------------------------------

def _stage_simulate(scenario, work: Path, prog: _Progress) -> dict:
    """Fig. 2: one normal and one faulty run (same noise) of the scenario's fault."""
    from robofdc.experiments.simulate import normal_vs_faulty
    prog.open(2 * scenario.simulation.n_steps, "simulate (Fig. 2)", "tick")
    return normal_vs_faulty(scenario, work / "figures" / FIGURE_FILES["fig02"],
                            progress=prog.update_to)


def _stage_diagnosis(scenario, sections, plan: ScalePlan, seed: int, work: Path,
                     prog: _Progress) -> tuple[dict, dict | None, Any]:
    from robofdc.diagnosis import default_observers
    from robofdc.experiments.diagnose import run_diagnosis
    settings = sections["diagnosis"]
    gains = sections.get("observers")
    captured: dict[str, Any] = {}

    def factory(nominal, y, tau, dt):
        obs = default_observers(nominal, y, tau, dt, gains,
                                max_samples=settings.nn_train_samples)
        captured["network"] = getattr(obs.get("ANHVSO"), "network", None)
        return obs

    prog.open(1, f"diagnosis ({plan.samples} samples)", "run")
    pat = re.compile(r"runs (\d+)/(\d+)")

    def on_msg(msg: str) -> None:
        m = pat.search(msg)
        if m:
            prog.total(int(m.group(2)))
            prog.update_to(int(m.group(1)))
        elif prog.bar is not None:
            prog.bar.set_postfix_str(msg[:60], refresh=True)

    out = work / "diagnosis"
    metrics = run_diagnosis(scenario, settings, samples=plan.samples, split=plan.split,
                            kernel=plan.kernel, seed=seed, out_dir=out, progress=on_msg,
                            observer_factory=factory, gains=gains)
    metrics.pop("provenance", None)  # this process's: the report's run_info records it
    prog.close()
    other = None
    if plan.other_split:
        other = _score_other_split(out / "dataset.parquet", settings, plan, seed, prog)
    return metrics, other, captured.get("network")


def _score_other_split(dataset: Path, settings, plan: ScalePlan, seed: int,
                       prog: _Progress) -> dict:
    """Score the same data set with the split the headline table did not use (SVM only)."""
    from robofdc.diagnosis import SPLITS, score_saved_dataset
    split = next(s for s in SPLITS if s != plan.split)
    if not dataset.is_file():
        return {"split": split, "skipped": "no dataset.parquet ([diagnosis] save_dataset = false)"}
    prog.say(f"diagnosis: scoring the same data set with the {split} split (SVM only)")
    quiet = dataclasses.replace(settings, baselines=())
    return score_saved_dataset(dataset, quiet, split, plan.kernel or settings.kernels[0], seed)


def _stage_control(scenario, sections, plan: ScalePlan, seed: int, network, work: Path,
                   prog: _Progress) -> dict:
    from robofdc.control.registry import CONTROLLERS
    from robofdc.experiments.control import FAULTS, run_control_experiment
    names = list(CONTROLLERS)
    dur = plan.control_duration_s or scenario.simulation.duration_s
    n_steps = int(round(dur * scenario.simulation.rate_hz))
    prog.open(n_steps * len(names), "control (5 controllers)", "tick")
    done: dict[str, int] = {}

    def on_tick(name: str, k: int) -> None:
        done[name] = k
        prog.update_to(sum(done.values()))

    res = run_control_experiment(scenario, sections["control"], controllers=names,
                                 faults=FAULTS, duration=plan.control_duration_s, seed=seed,
                                 out_dir=work / "control", progress=on_tick, network=network,
                                 observer_gains=sections.get("observers"))
    prog.close()
    return res


def _stage_detection(scenario, sections, plan, seed, network, work, prog) -> dict:
    """Beyond-the-paper measures (:func:`robofdc.detection.detection_experiment`)."""
    from robofdc.detection import detection_experiment
    prog.open(2, "detection (ANHVSO threshold detector)", "batch")
    res = detection_experiment(scenario, sections["diagnosis"], seed=seed, network=network,
                               observer_gains=sections.get("observers"),
                               fault_joints=plan.detection_joints,
                               calibration_runs=plan.detection_calibration_runs,
                               progress=lambda d, t: prog.update_to(d))
    prog.close()
    return res


class _Missing(Exception):
    """A stage cannot run in this checkout (its module is absent)."""


# --- the pipeline -----------------------------------------------------------------------

def reproduce(out_dir: str | Path, *, scale: str | ScalePlan = "quick", seed: int = 0,
              config: str | Path | None = None, progress: bool = True,
              overrides: Mapping[str, Mapping[str, Any]] | None = None,
              control_campaign: str | Path | None = None) -> dict:
    """Run the paper's pipeline end to end and write its report.

    Parameters
    ----------
    out_dir : path
        Directory of the report; replaced as a whole, only once the new one is
        complete (see the module docstring for its content).
    scale : {"quick", "paper", "smoke"} or ScalePlan
        ``"quick"``: 10,000 diagnosis samples from 364 runs (``docs/diagnosis.md``,
        "The quick scale"), 3 s control runs; ``"paper"``: 2,000,000 samples as in the
        paper; ``"smoke"``: a few seconds of work for tests (not a result).
    seed : int
        Seed of every random draw (overrides ``[simulation] seed``).
    config : path, optional
        TOML configuration: scenario sections, ``[observers]``, ``[diagnosis]``,
        ``[control]`` (``robofdc config`` lists the keys). Its keys win over the scale's.
    progress : bool
        Progress bars (tqdm) and stage messages on stderr.
    overrides : mapping, optional
        Section -> keys that win over the configuration's (``--robot``, ``--model``).
    control_campaign : path, optional
        A finished control campaign's directory (not run here): its metrics go to
        ``control_campaign``, its order table and figure to the report.

    Returns
    -------
    dict
        The content of ``metrics.json``: ``plan``, ``stages`` (status per stage),
        ``simulation``, ``diagnosis``, ``diagnosis_other_split``, ``control``,
        ``detection``, ``comparison``, ``differences``, ``paper`` (quoted values),
        ``config_toml`` and ``run_info`` (wall time per stage, peak RSS, versions,
        commit: everything that differs between two runs with the same seed), plus
        ``report_path``.

    Raises
    ------
    ConfigError
        Bad scale, seed, configuration or output path (before any computation).
    """
    from robofdc.campaign.control_results import load_control_results
    from robofdc.config import to_toml
    from robofdc.diagnosis import check_references, check_samples, check_time_base
    from robofdc.params import check_int
    from robofdc.report import compare_with_paper, paper
    from robofdc.report import html as report_html

    t_start = time.perf_counter()
    started = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    plan = scale_plan(scale)
    seed = check_int("--seed", seed, low=0, high=2**32 - 1)
    final = Path(out_dir).absolute()
    if final.exists() and not final.is_dir():
        raise bad("--out", "a directory", str(out_dir))
    scenario, sections = load_config(config, plan, seed, overrides)
    check_samples(plan.samples)
    check_time_base(scenario, sections["diagnosis"])
    check_references(scenario, sections["diagnosis"], per_run_elsewhere=True)
    toml = to_toml(sections)
    campaign = None if control_campaign is None else load_control_results(control_campaign)

    prog = _Progress(progress)
    final.parent.mkdir(parents=True, exist_ok=True)
    _clean_stale(final)
    work = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
    try:
        (work / "figures").mkdir()
        (work / "config.toml").write_text(toml)
        stages: dict[str, dict] = {}
        wall: dict[str, float] = {}
        result: dict[str, Any] = {}
        network = None

        def stage(name: str, fn: Callable[[], Any]) -> Any:
            t = time.perf_counter()
            prog.say(f"stage {name} ...")
            try:
                value = fn()
                stages[name] = {"status": "ok"}
            except (ImportError, _Missing) as exc:
                value = None
                stages[name] = {"status": "missing", "reason": f"{exc}"}
                prog.say(f"stage {name} missing: {exc}")
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as exc:  # a failed stage is reported, not hidden
                value = None
                first = (str(exc).strip().splitlines() or [""])[0][:300]
                stages[name] = {"status": "failed",
                                "reason": f"{exc.__class__.__name__}: {first}",
                                "traceback": traceback.format_exc(limit=6)}
                prog.say(f"stage {name} FAILED: {exc.__class__.__name__}: {exc}")
            finally:
                prog.close()
            wall[name] = time.perf_counter() - t
            return value

        result["simulation"] = stage("simulate", lambda: _stage_simulate(scenario, work, prog))
        diag = stage("diagnosis", lambda: _stage_diagnosis(scenario, sections, plan, seed,
                                                           work, prog))
        timings: dict[str, Any] = {}
        if diag is not None:
            d_metrics, d_other, network = diag
            result["diagnosis"], timings["diagnosis"] = split_timings(d_metrics)
            if d_other is not None:
                result["diagnosis_other_split"], timings["diagnosis_other_split"] = \
                    split_timings(d_other)
            ds = work / "diagnosis" / "dataset.parquet"
            if ds.is_file():
                os.replace(ds, work / "dataset.parquet")
        ctl = stage("control", lambda: _stage_control(scenario, sections, plan, seed, network,
                                                      work, prog))
        if ctl is not None:
            result["control"] = ctl
        det = stage("detection", lambda: _stage_detection(scenario, sections, plan, seed,
                                                          network, work, prog))
        if det is not None:
            result["detection"], timings["detection"] = split_timings(jsonable(det))

        t = time.perf_counter()
        prog.say("stage report ...")
        figures: dict[str, Path] = {FIGURE_FILES["fig02"]: work / "figures" / FIGURE_FILES["fig02"]}
        for key, (st, src) in _STAGE_FIGURES.items():
            p = work / st / src
            if p.is_file():
                dst = work / "figures" / FIGURE_FILES[key]
                shutil.copyfile(p, dst)
                figures[FIGURE_FILES[key]] = dst
        if campaign is not None:  # a finished control campaign's order table and figure
            result["control_campaign"], fig = campaign
            result["control_campaign_dir"] = str(Path(control_campaign).absolute())
            if fig is not None:
                figures[fig.name] = Path(shutil.copy(fig, work / "figures" / fig.name))
        metrics: dict[str, Any] = {
            "schema": "robofdc.reproduce/1",
            "scale": plan.name, "seed": seed, "robot": scenario.robot.title,
            "plan": jsonable(dataclasses.asdict(plan)),
            "stages": stages,
            **jsonable(result),
            "paper": paper.as_json(),
            "config_toml": toml,
        }
        metrics["comparison"], metrics["differences"] = compare_with_paper(metrics)
        metrics["comparison"] = jsonable(metrics["comparison"])
        stages["report"] = {"status": "ok"}
        wall["report"] = time.perf_counter() - t
        run_info = {
            "started_utc": started,
            "stage_wall_s": wall,
            "total_wall_s": time.perf_counter() - t_start,
            "stage_timings_s": jsonable(timings),
            **provenance(),
        }
        metrics["run_info"] = run_info
        report_html.write(work / "report.html", metrics, figures)
        wall["report"] = time.perf_counter() - t
        run_info["total_wall_s"] = time.perf_counter() - t_start
        run_info["peak_rss_mib"] = peak_rss_mib()
        (work / "metrics.json").write_text(json.dumps(metrics, indent=1, allow_nan=False) + "\n")
        _commit_dir(work, final)
    except BaseException:
        prog.close()
        shutil.rmtree(work, ignore_errors=True)
        raise
    metrics["report_path"] = str(final / "report.html")
    return metrics
