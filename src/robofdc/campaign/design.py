"""Campaign designs: grid or random points over scenario parameters, from a TOML file.

A campaign configuration is a scenario configuration (every section of
:data:`robofdc.config.SCENARIO_SECTIONS`, plus ``[observers]`` and ``[diagnosis]``;
a control campaign's sections are :func:`campaign_schema`'s, see
:mod:`robofdc.campaign.control_design`) with two more tables:

``[campaign]`` (:class:`CampaignSettings`)
    what the campaign runs (``kind``: the observers or the controllers), the design
    kind, its size, the campaign seed and the metric settings;
``[sweep]``
    the swept parameters (:data:`SWEEP_KEYS`). For a ``grid`` design every key is a
    list of values (or one value) and the points are their Cartesian product, in
    key order of :data:`SWEEP_KEYS`, repeated ``replicates`` times. For a ``random``
    design every key is a list (uniform choice), a table ``{low = a, high = b}``
    (uniform; ``log = true`` for log-uniform; integers inclusive for integer keys) or
    one value; ``points`` points are drawn.

Every point has its own seed, derived from the campaign seed and the point index only
(:func:`point_seed`), and random points are drawn from a generator of their own index,
so point *i* is the same whatever the number of points or the order of execution.

Example::

    [simulation]
    duration_s = 1.2

    [campaign]
    design = "grid"
    runs_per_point = 2

    [sweep]
    noise_position_deg = [0.001, 0.005]
    fault_kind = ["actuator", "sensor"]
    fault_scale = [0.5, 1.0, 2.0]
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.campaign.control_design import (KINDS, check_control_doc,
                                             check_control_time_base, control_schema,
                                             robot_sections)
from robofdc.config import SCENARIO_SECTIONS, as_dict, override, read_toml
from robofdc.errors import ConfigError, bad
from robofdc.faults import FAULT_KINDS
from robofdc.params import (check_bool, check_choice, check_int, check_real, param,
                            set_field)
from robofdc.scenario import ROBOT_NAMES, Scenario

#: Design kinds.
DESIGNS: tuple[str, ...] = ("grid", "random")
#: Torque-network options of the NHVSO / ANHVSO.
NN_MODES: tuple[str, ...] = ("train", "none")
#: Format version of the manifest and shards (part of the design hash); 2: shards hold
#: each run's reference parameters; 3: ``[campaign] kind`` (control campaigns), shards
#: hold ``noise_scale`` and ``model_friction``.
FORMAT_VERSION = 3


@dataclass(frozen=True)
class CampaignSettings:
    """``[campaign]``: design, size, seed and metric settings of ``robofdc campaign``."""

    kind: str = param("observers", "-", "what every point runs: observers (detection, "
                      "isolation, classification) | control (the fault-tolerant "
                      "controllers, [control_campaign])")
    design: str = param("grid", "-", "grid | random")
    points: int = param(0, "-", "number of random points (random design; 0 for a grid)")
    replicates: int = param(1, "-", "grid: times each grid point is repeated (own seeds)")
    runs_per_point: int = param(2, "-", "runs simulated per point (same parameters, own noise)")
    seed: int = param(0, "-", "campaign seed: every point's seed derives from it and the index")
    detector_quantile: float = param(0.999, "-", "threshold = this quantile of the detection "
                                     "statistic over fault-free calibration windows")
    calibration_runs: int = param(4, "-", "fault-free runs of the base scenario that set the "
                                  "detector normalisation and threshold (>= 2)")
    settle_s: float = param(0.3, "s", "time after the onset left out of the isolation and "
                            "magnitude estimates (observer transient)")
    classifier: bool = param(True, "-", "train an SVM per observer on a base-scenario "
                             "data set at campaign start and score every task's windows")
    classifier_samples: int = param(4000, "-", "samples of the classifier's training set")
    nn: str = param("train", "-", "NHVSO/ANHVSO torque network: train | none")
    nn_train_runs: int = param(4, "-", "fault-free base-scenario runs the network is trained on")
    nn_max_iter: int = param(200, "-", "optimiser iterations of the network training")
    nn_hidden: int = param(32, "-", "hidden neurons of the network")

    def __post_init__(self) -> None:
        set_field(self, "kind", check_choice("kind", self.kind, KINDS))
        set_field(self, "design", check_choice("design", self.design, DESIGNS))
        set_field(self, "points", check_int("points", self.points, low=0, high=1_000_000))
        if self.design == "random" and self.points < 1:
            raise bad("points", "a number of points >= 1 for a random design", self.points)
        if self.design == "grid" and self.points != 0:
            raise bad("points", "0 (a grid's size is the product of its [sweep] lists)",
                      self.points)
        set_field(self, "replicates", check_int("replicates", self.replicates, low=1,
                                                high=100_000))
        set_field(self, "runs_per_point", check_int("runs_per_point", self.runs_per_point,
                                                    low=1, high=10_000))
        set_field(self, "seed", check_int("seed", self.seed, low=0, high=2**63 - 1))
        q = check_real("detector_quantile", self.detector_quantile, low=0.0, low_open=True,
                       high=1.0)
        if q == 1.0:
            raise bad("detector_quantile", "a number < 1", self.detector_quantile)
        set_field(self, "detector_quantile", q)
        set_field(self, "calibration_runs", check_int("calibration_runs",
                                                      self.calibration_runs, low=2, high=10_000))
        set_field(self, "settle_s", check_real("settle_s", self.settle_s, low=0.0, high=1e5))
        set_field(self, "classifier", check_bool("classifier", self.classifier))
        set_field(self, "classifier_samples", check_int(
            "classifier_samples", self.classifier_samples, low=8, high=100_000_000))
        if self.classifier_samples % 4:
            raise bad("classifier_samples", "a multiple of 4", self.classifier_samples)
        set_field(self, "nn", check_choice("nn", self.nn, NN_MODES))
        set_field(self, "nn_train_runs", check_int("nn_train_runs", self.nn_train_runs,
                                                   low=1, high=10_000))
        set_field(self, "nn_max_iter", check_int("nn_max_iter", self.nn_max_iter, low=1,
                                                 high=100_000))
        set_field(self, "nn_hidden", check_int("nn_hidden", self.nn_hidden, low=1, high=4096))


class SweepKey(NamedTuple):
    """A swept parameter: where it goes in the scenario, its unit and its type."""

    section: str | None  #: scenario section it overrides (None: a factor, ``*_scale``)
    field: str
    unit: str
    kind: str            #: "real", "int", "bool" or "choice"
    doc: str


#: Parameters a ``[sweep]`` table may vary, in grid order.
SWEEP_KEYS: dict[str, SweepKey] = {
    "robot": SweepKey("robot", "name", "-", "choice", "the robot, with its defaults "
                      "(control campaigns): " + " | ".join(ROBOT_NAMES)),
    "noise_position_deg": SweepKey("noise", "position_deg", "deg", "real",
                                   "position-noise std, every joint"),
    "noise_torque_Nm": SweepKey("noise", "torque_Nm", "N*m", "real",
                                "torque-noise std, every joint"),
    "noise_scale": SweepKey(None, "noise_scale", "-", "real",
                            "multiplies [noise] position_deg and torque_Nm"),
    "fault_kind": SweepKey("fault", "kind", "-", "choice", " | ".join(FAULT_KINDS)),
    "fault_joint": SweepKey("fault", "joint", "-", "int", "faulty joint, 1..n"),
    "fault_scale": SweepKey(None, "scale", "-", "real",
                            "multiplies [fault] actuator_Nm and sensor_deg"),
    "actuator_Nm": SweepKey("fault", "actuator_Nm", "N*m", "real", "actuator fault torque"),
    "sensor_deg": SweepKey("fault", "sensor_deg", "deg", "real", "sensor fault offset"),
    "onset_s": SweepKey("fault", "onset_s", "s", "real", "fault onset"),
    "mass_scale": SweepKey("model", "mass_scale", "-", "real", "nominal/plant link masses"),
    "inertia_scale": SweepKey("model", "inertia_scale", "-", "real",
                              "nominal/plant link inertias"),
    "model_friction": SweepKey("model", "friction", "-", "bool",
                               "whether the nominal model knows the plant's friction"),
}
#: The choices of the ``choice`` keys.
_CHOICES = {"fault_kind": FAULT_KINDS, "robot": ROBOT_NAMES}


class Point(NamedTuple):
    """One design point: its index, its seed and the values of the swept keys."""

    index: int
    seed: int
    values: dict


class Campaign(NamedTuple):
    """A validated campaign: base sections, settings, points and the design hash.

    Attributes
    ----------
    sections : dict of str -> parameter object
        The base scenario's sections, ``[observers]`` and ``[diagnosis]``.
    settings : CampaignSettings
    sweep : dict
        The ``[sweep]`` table as written (normalised values).
    points : list of Point
    design_hash : str
        SHA-256 of the canonical JSON of everything above (see :func:`design_hash`).
    robots : dict of str -> dict, optional
        With ``[sweep] robot``: each robot's sections (its defaults under the file's
        values); ``sections`` is then the first robot's.
    """

    sections: dict
    settings: CampaignSettings
    sweep: dict
    points: list
    design_hash: str
    robots: Mapping | None = None

    @property
    def base(self) -> Scenario:
        """The base scenario (the configuration without its sweep)."""
        return Scenario(**{k: self.sections[k] for k in SCENARIO_SECTIONS})


def campaign_schema(kind: str = "observers") -> dict[str, type]:
    """Sections a campaign file of ``kind`` may hold besides ``[sweep]``."""
    if kind == "control":
        return {**SCENARIO_SECTIONS, **control_schema(), "campaign": CampaignSettings}
    from robofdc.diagnosis import DiagnosisSettings
    from robofdc.observers import ObserverGains
    return {**SCENARIO_SECTIONS, "observers": ObserverGains, "diagnosis": DiagnosisSettings,
            "campaign": CampaignSettings}


def point_seed(campaign_seed: int, index: int) -> int:
    """Seed of point ``index``: a function of the campaign seed and the index only."""
    state = np.random.SeedSequence([campaign_seed, 0x63616D70, index]).generate_state(
        1, dtype=np.uint64)[0]
    return int(state % (2**63 - 1))


def _check_value(key: str, value: Any, bases: Sequence[Mapping[str, Any]]) -> Any:
    """One value of a swept key, validated by the section it lands in (of every robot's
    sections, ``bases``); ConfigError names it."""
    spec = SWEEP_KEYS[key]
    where = f"sweep.{key}"
    if spec.kind == "choice":
        return check_choice(where, value, _CHOICES[key])
    if spec.kind == "bool":
        return check_bool(where, value)
    if spec.kind == "int":
        # the joints of the robot (the sections' per-joint lists have its count)
        v = check_int(where, value, low=1, high=min(b["trajectory"].n_joints for b in bases))
    else:
        v = check_real(where, value)
    if spec.section is None:  # a factor; noise x0 would leave the noise-sized gains at 0
        return check_real(where, v, low=0.0, low_open=key == "noise_scale", high=1e4)
    for base in bases:
        try:
            dataclasses.replace(base[spec.section], **{spec.field: v})
        except ConfigError as exc:
            msg = str(exc)
            # "position_deg: expected ..., got ..." -> "sweep.noise_position_deg: expected ..."
            tail = msg.split(": ", 1)[1] if ": " in msg else msg
            raise ConfigError(f"{where}: {tail}") from None
    return v


def _grid_values(key: str, spec: Any, bases) -> list:
    if isinstance(spec, Mapping):
        raise bad(f"sweep.{key}", "a list of values (or one value) for a grid design",
                  dict(spec))
    items = list(spec) if isinstance(spec, list) else [spec]
    if not items:
        raise bad(f"sweep.{key}", "a non-empty list of values", spec)
    out = [_check_value(key, v, bases) for v in items]
    if len(set(map(repr, out))) != len(out):
        raise bad(f"sweep.{key}", "distinct values", spec)
    return out


class _Sampler(NamedTuple):
    kind: str        # "const", "choice", "uniform", "loguniform", "integers"
    args: tuple


def _random_sampler(key: str, spec: Any, bases) -> _Sampler:
    where = f"sweep.{key}"
    if isinstance(spec, list):
        if not spec:
            raise bad(where, "a non-empty list of values", spec)
        return _Sampler("choice", tuple(_check_value(key, v, bases) for v in spec))
    if not isinstance(spec, Mapping):
        return _Sampler("const", (_check_value(key, spec, bases),))
    if SWEEP_KEYS[key].kind in ("choice", "bool"):
        raise bad(where, "a list of choices (not a range)", dict(spec))
    unknown = sorted(set(spec) - {"low", "high", "log"})
    if unknown or "low" not in spec or "high" not in spec:
        raise bad(where, "a table {low = ..., high = ...} (optionally log = true)", dict(spec))
    lo = _check_value(key, spec["low"], bases)
    hi = _check_value(key, spec["high"], bases)
    if hi < lo:
        raise bad(f"{where}.high", f"a value >= low = {lo!r}", spec["high"])
    log = check_bool(f"{where}.log", spec.get("log", False))
    if SWEEP_KEYS[key].kind == "int":
        if log:
            raise bad(f"{where}.log", "false for an integer key", spec["log"])
        return _Sampler("integers", (int(lo), int(hi)))
    if log:
        if lo <= 0:
            raise bad(f"{where}.low", "a number > 0 for log = true", spec["low"])
        return _Sampler("loguniform", (float(lo), float(hi)))
    return _Sampler("uniform", (float(lo), float(hi)))


def _draw(s: _Sampler, rng: np.random.Generator) -> Any:
    if s.kind == "const":
        return s.args[0]
    if s.kind == "choice":
        return s.args[int(rng.integers(len(s.args)))]
    if s.kind == "integers":
        return int(rng.integers(s.args[0], s.args[1] + 1))
    if s.kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(s.args[0]), math.log(s.args[1]))))
    return float(rng.uniform(*s.args))


def _json_value(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def design_hash(sections: Mapping[str, Any], settings: CampaignSettings, sweep: Mapping,
                points: Sequence[Point], robots: Mapping | None = None) -> str:
    """SHA-256 (hex) of the canonical JSON of the whole design.

    Two configurations with the same hash run the same tasks with the same seeds;
    the manifest of an output directory stores it, and a different one is refused.
    """
    doc = {"format": FORMAT_VERSION, "sections": as_dict(sections),
           "campaign": as_dict(settings), "sweep": sweep,
           "points": [[p.index, p.seed, p.values] for p in points]}
    if robots:
        doc["robots"] = {name: as_dict(secs) for name, secs in robots.items()}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=_json_value)
    return hashlib.sha256(text.encode()).hexdigest()


def build_campaign(doc: Mapping[str, Any]) -> Campaign:
    """Validate a parsed campaign document and expand its design.

    Parameters
    ----------
    doc : mapping
        A parsed TOML document (see the module docstring).

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        One line naming the first bad key (``sweep.fault_scale: expected ...``).
    """
    if not isinstance(doc, Mapping):
        raise bad("config", "a TOML document", doc)
    doc = dict(doc)
    sweep_doc = doc.pop("sweep", {})
    if not isinstance(sweep_doc, Mapping):
        raise bad("sweep", "a TOML table [sweep]", sweep_doc)
    # a campaign sweeps the model mismatch ([sweep] mass_scale, ...): its nominal model
    # is the scaled one unless the file says otherwise (an identified model would
    # recover the plant whatever the scales)
    model = doc.get("model", {})
    if isinstance(model, Mapping) and "source" not in model:
        doc["model"] = {**model, "source": "scaled"}
    table = doc.get("campaign", {})
    kind = check_choice("campaign.kind", table.get("kind", "observers") if
                        isinstance(table, Mapping) else "observers", KINDS)
    for key in sweep_doc:
        if key not in SWEEP_KEYS:
            raise bad(f"sweep.{key}", f"one of {list(SWEEP_KEYS)}", key)
    if kind == "control":
        check_control_doc(doc, sweep_doc)
    elif "robot" in sweep_doc:
        raise bad("sweep.robot", 'a control campaign ([campaign] kind = "control") to sweep '
                  "robots", sweep_doc["robot"])
    robots = robot_sections(doc, sweep_doc.get("robot"), campaign_schema(kind))
    sections = next(iter(robots.values()))
    bases = list(robots.values())
    settings: CampaignSettings = sections["campaign"]
    for secs in bases:
        secs.pop("campaign")
    if "robot" not in sweep_doc:
        robots = None
    if not sweep_doc:
        raise bad("sweep", f"at least one swept key among {list(SWEEP_KEYS)}", {})
    for key, spec in sweep_doc.items():
        for v in (spec if isinstance(spec, list) else [spec]):
            if isinstance(v, float) and not math.isfinite(v):
                raise bad(f"sweep.{key}", "finite numbers", v)
            if isinstance(v, (list, dict, Mapping)) and isinstance(spec, list):
                raise bad(f"sweep.{key}", "a list of plain values", spec)
    keys = [k for k in SWEEP_KEYS if k in sweep_doc]
    points: list[Point] = []
    if settings.design == "grid":
        axes = [_grid_values(k, sweep_doc[k], bases) for k in keys]
        n = math.prod(len(a) for a in axes) * settings.replicates
        if n > 1_000_000:
            raise bad("sweep", "a grid of at most 1,000,000 points", n)
        combos = list(itertools.product(*axes))
        for r in range(settings.replicates):
            for combo in combos:
                i = len(points)
                points.append(Point(i, point_seed(settings.seed, i), dict(zip(keys, combo))))
        norm_sweep = {k: list(a) for k, a in zip(keys, axes)}
    else:
        samplers = {k: _random_sampler(k, sweep_doc[k], bases) for k in keys}
        for i in range(settings.points):
            rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 0x64657369, i]))
            points.append(Point(i, point_seed(settings.seed, i),
                                {k: _draw(samplers[k], rng) for k in keys}))
        norm_sweep = {k: [s.kind, list(s.args)] for k, s in samplers.items()}
    campaign = Campaign(sections, settings, norm_sweep, points,
                        design_hash(sections, settings, norm_sweep, points, robots), robots)
    if kind == "control":
        fault = campaign.sections["fault"]
        check_control_time_base(robots or {"": sections}, {fault.onset_s} | {
            p.values["onset_s"] for p in points if "onset_s" in p.values}, "onset_s" in keys)
    else:
        check_time_base(campaign)
    return campaign


def point_scenario(campaign: Campaign, point: Point) -> Scenario:
    """The scenario of one point: the base with the point's values applied.

    The point's runs use ``point.seed`` and ``runs_per_point``.
    """
    base = Scenario(**{k: point_sections(campaign, point)[k] for k in SCENARIO_SECTIONS})
    over: dict[str, dict[str, Any]] = {}
    scale = {"fault_scale": 1.0, "noise_scale": 1.0}
    for key, value in point.values.items():
        spec = SWEEP_KEYS[key]
        if spec.section is None:
            scale[key] = float(value)
        else:
            over.setdefault(spec.section, {})[spec.field] = value
    fault = dataclasses.replace(base.fault, **over.pop("fault", {}))
    if scale["fault_scale"] != 1.0:
        fault = dataclasses.replace(fault, actuator_Nm=fault.actuator_Nm * scale["fault_scale"],
                                    sensor_deg=fault.sensor_deg * scale["fault_scale"])
    parts = {name: dataclasses.replace(getattr(base, name), **over.get(name, {}))
             for name in SCENARIO_SECTIONS if name != "fault"}
    parts["fault"] = fault
    k = scale["noise_scale"]
    if k != 1.0:
        noise = parts["noise"]
        parts["noise"] = dataclasses.replace(
            noise, position_deg=tuple(k * x for x in noise.position_deg),
            torque_Nm=tuple(k * x for x in noise.torque_Nm))
    parts["simulation"] = dataclasses.replace(parts["simulation"], seed=point.seed,
                                              runs=campaign.settings.runs_per_point)
    return Scenario(**parts)


def point_sections(campaign: Campaign, point: Point) -> dict:
    """The sections a point starts from: its robot's (``[sweep] robot``) or the base's."""
    if campaign.robots and "robot" in point.values:
        return campaign.robots[point.values["robot"]]
    return campaign.sections


def check_time_base(campaign: Campaign) -> None:
    """Refuse windows and onsets that leave no fault-free or faulty window in a run."""
    sim = campaign.sections["simulation"]
    diag = campaign.sections["diagnosis"]
    window, _, warm = diag.ticks(sim.rate_hz)
    if warm + window > sim.n_steps:
        raise bad("diagnosis.window_s", f"warmup_s + window_s <= the run's {sim.duration_s:g} s",
                  f"{diag.warmup_s:g} + {diag.window_s:g} s")
    onsets = {campaign.sections["fault"].onset_s}
    for p in campaign.points:
        onsets.add(p.values.get("onset_s", campaign.sections["fault"].onset_s))
    where = "sweep.onset_s" if "onset_s" in campaign.sweep else "fault.onset_s"
    lo_ok = diag.warmup_s + diag.window_s
    hi_ok = sim.duration_s - diag.window_s
    for onset in sorted(onsets):
        if not (lo_ok <= onset <= hi_ok):
            raise bad(where, f"onsets in [warmup_s + window_s, duration_s - window_s] = "
                      f"[{lo_ok:g}, {hi_ok:g}] s", onset)


def load_campaign(path: str | Path, robot: Mapping[str, str] | None = None,
                  model: Mapping[str, str] | None = None) -> Campaign:
    """Read and validate a campaign TOML file (:func:`build_campaign`); ``robot``,
    ``model``: ``[robot]`` and ``[model]`` keys that win over the file's (``--robot``,
    ``--model``)."""
    doc = read_toml(path)
    for section, values in (("robot", robot), ("model", model)):
        if values:
            override(doc, section, values)
    return build_campaign(doc)
