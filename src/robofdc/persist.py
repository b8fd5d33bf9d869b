"""Trained diagnosis pipelines saved to, and loaded from, one file that cannot run code.

``robofdc diagnose --save-model PATH`` writes everything needed to classify new
recordings (``robofdc diagnose --load-model PATH --input LOG``): the configuration the
nominal model and the observers are rebuilt from, the torque network's weights, the
window and hop, the fault-free reference energies and one trained SVM pipeline
(``LogEnergy -> StandardScaler -> one-against-one SVM``) per observer.

File format (``format_version`` 2; version 1 files, which have no ``nominal.json``,
still load: their nominal model is rebuilt from the configuration): a ZIP container
holding exactly

* ``manifest.json`` -- UTF-8 JSON: ``format = "robofdc-model"``, ``format_version``,
  ``robofdc_version``, ``kernel``, ``classes``, ``features``, ``observers`` (names, in
  order), ``default_observer``, ``n_joints``, ``rate_hz``, ``dt_s``, ``window_ticks``,
  ``hop_ticks``, ``warmup_ticks`` and the same in seconds, ``config_toml`` (the
  ``[simulation]`` ... ``[observers]`` ``[diagnosis]`` sections of the training run)
  and ``members`` (SHA-256 of every other member);
* ``network.npz`` -- the :class:`~robofdc.observers.TorqueNetwork` arrays (absent when
  the observers had none), read with ``allow_pickle=False``;
* ``nominal.json`` -- the observers' nominal model (:mod:`robofdc.robots.modelfile`'s
  document: link masses, centres of mass and inertias, motor inertia and friction),
  so that a model identified from the training runs (``[model] source =
  "identified"``) or read from a file is the one the loaded observers use;
* ``reference.npz`` -- one array of shape (12,) per observer: the median energy of
  each feature over the normal training windows (rad^2, then (N*m)^2), read with
  ``allow_pickle=False``;
* ``calibration.json`` (only in a model calibrated on the robot it meets,
  ``robofdc diagnose --load-model M --healthy LOG --input LOG2 --save-model M2``):
  ``{"energy_scale": {observer: [2 n factors]}}`` (:mod:`robofdc.calibration`); the
  manifest then also holds ``calibration``, what the calibration re-estimated. Its
  ``nominal.json`` and ``network.npz`` are the calibrated ones. A robofdc that predates
  calibration refuses such a file (a member too many) rather than misread it;
* ``svm/<observer>.skops`` -- the scikit-learn pipeline in skops' format, loaded only
  after :func:`skops.io.get_untrusted_types` shows no type outside skops' defaults and
  :data:`TRUSTED_TYPES` (:func:`load_classifier_bytes`; the campaign's stored
  classifiers go through the same check).

Nothing is ever unpickled. A file that is not such a container, has a member too many
or too few, fails a checksum, or holds any other type is refused with a one-line
:class:`~robofdc.errors.ConfigError` before anything in it is instantiated.
"""

from __future__ import annotations

import hashlib
import io
import json
import tomllib
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from robofdc.errors import ConfigError, bad

#: Value of ``manifest["format"]``.
MODEL_FORMAT = "robofdc-model"
#: The ``manifest["format_version"]`` this version writes.
FORMAT_VERSION = 2
#: The versions it reads.
READ_VERSIONS = (1, 2)
#: Observer used by ``--load-model`` unless told otherwise (the paper's best).
DEFAULT_OBSERVER = "ANHVSO"
#: Largest model file read, bytes (a guard against zip bombs; a model is ~100 kB).
MAX_MODEL_BYTES = 256 * 2**20
#: Types trusted when loading a stored classifier, besides those skops trusts by
#: default (scikit-learn estimators, numpy arrays and dtypes): what
#: :func:`robofdc.classify.make_svm` builds. Any other type in a file makes
#: :func:`load_classifier_bytes` refuse it without loading anything. Model files and
#: the campaign's stored classifiers share this one list.
TRUSTED_TYPES: tuple[str, ...] = (
    "robofdc.classify.LogEnergy",
    "robofdc.gaussian_svm.NystroemSVC",
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.multiclass.OneVsOneClassifier",
    "sklearn.svm._classes.LinearSVC",
    # the Gaussian SVM of files written before robofdc.gaussian_svm.NystroemSVC: one
    # Nystroem -> LinearSVC pipeline per binary machine
    "sklearn.kernel_approximation.Nystroem",
)


@dataclass(frozen=True, eq=False)
class DiagnosisModel:
    """A trained diagnosis pipeline, ready to classify recordings.

    Attributes
    ----------
    manifest : dict
        The JSON manifest (see the module docs).
    observers : dict of str -> Observer
        Rebuilt from the configuration and the network, in the manifest's order.
    classifiers : dict of str -> Pipeline
        Fitted SVM pipeline per observer; ``predict(X)`` with X of shape
        (n_windows, 12) of energies gives class indices into ``manifest["classes"]``.
    reference : dict of str -> ndarray of shape (12,)
        Median fault-free window energy per feature (rad^2, then (N*m)^2).
    network : TorqueNetwork or None
    energy_scale : dict of str -> ndarray of shape (12,), or None
        Factor on each feature's energy before the classifier and the joint rule, per
        observer: set by :func:`robofdc.calibration.calibrate` (the fault-free level of
        the robot met brought to ``reference``); None (no factor) as loaded.
    """

    manifest: dict
    observers: dict
    classifiers: dict
    reference: dict
    network: Any = None
    energy_scale: dict | None = None

    @property
    def dt(self) -> float:
        """Sample period the observers and windows were built for, s."""
        return float(self.manifest["dt_s"])

    @property
    def n_joints(self) -> int:
        """Joint count of the robot the model was trained on."""
        return int(self.manifest["n_joints"])

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names of that robot, in order (``RobotModel.joint_names`` of the
        observers' nominal model; ``joint1..joint6`` for the PUMA 560)."""
        return tuple(next(iter(self.observers.values())).nominal.joint_names)

    @property
    def window(self) -> int:
        """Window length, ticks."""
        return int(self.manifest["window_ticks"])

    @property
    def hop(self) -> int:
        """Distance between window starts, ticks."""
        return int(self.manifest["hop_ticks"])

    @property
    def warmup(self) -> int:
        """No window starts before this tick of a recording (observer start-up), ticks."""
        return int(self.manifest["warmup_ticks"])

    @property
    def classes(self) -> tuple[str, ...]:
        """Class names, in the order of the classifiers' class indices."""
        return tuple(self.manifest["classes"])


# --- building and writing ------------------------------------------------------------

def model_from_training(scenario, settings, observers: Mapping[str, Any],
                        classifiers: Mapping[str, Any], features: Mapping[str, np.ndarray],
                        label: np.ndarray, train: np.ndarray, kernel: str,
                        config_toml: str) -> DiagnosisModel:
    """Collect what :func:`robofdc.experiments.diagnose.run_diagnosis` trained.

    Parameters
    ----------
    scenario : Scenario
    settings : DiagnosisSettings
    observers : dict of str -> SlidingObserver
        The paper's observers (stand-ins cannot be saved: they have no configuration).
    classifiers : dict of str -> Pipeline
        Fitted on the training split.
    features : dict of str -> ndarray of shape (n_samples, 2 n_joints)
    label : ndarray of shape (n_samples,)
    train : ndarray of int
        Training sample indices (the reference energies come from them only).
    kernel : str
    config_toml : str
        The configuration of the run (scenario sections, ``[observers]``, ``[diagnosis]``).
    """
    from robofdc import __version__
    from robofdc.faults import CLASSES
    from robofdc.features import feature_names
    from robofdc.observers import SlidingObserver
    names = list(observers)
    if not names or set(names) != set(classifiers):
        raise bad("--save-model", "one trained classifier per observer",
                  (names, list(classifiers)))
    network = None
    for name, obs in observers.items():
        if not isinstance(obs, SlidingObserver):
            raise bad("--save-model", "the paper's observers (VSO, HVSO, NHVSO, ANHVSO)",
                      f"{name}: {type(obs).__name__}")
        if obs.network is not None:
            network = obs.network
    sim = scenario.simulation
    window, hop, warm = settings.ticks(sim.rate_hz)
    train = np.asarray(train)
    normal = train[np.asarray(label)[train] == 0]
    if normal.size == 0:
        raise bad("--save-model", "normal windows in the training set", 0)
    reference = {n: np.maximum(np.median(np.asarray(features[n], dtype=float)[normal], axis=0),
                               1e-300) for n in names}
    manifest = {
        "format": MODEL_FORMAT, "format_version": FORMAT_VERSION,
        "robofdc_version": __version__, "kernel": kernel,
        "classes": list(CLASSES),
        "features": list(feature_names(next(iter(observers.values())).nominal.n_joints)),
        "observers": names, "robot": scenario.robot.label,
        "default_observer": DEFAULT_OBSERVER if DEFAULT_OBSERVER in names else names[-1],
        "n_joints": int(next(iter(observers.values())).nominal.n_joints),
        "rate_hz": float(sim.rate_hz), "dt_s": float(sim.dt),
        "window_ticks": int(window), "hop_ticks": int(hop), "warmup_ticks": int(warm),
        "window_s": float(settings.window_s), "hop_s": float(settings.hop_s),
        "warmup_s": float(settings.warmup_s),
        "config_toml": config_toml,
    }
    return DiagnosisModel(manifest, dict(observers), dict(classifiers), reference, network)


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()})
    return buf.getvalue()


def model_to_bytes(model: DiagnosisModel) -> bytes:
    """The model file's content (see the module docs for the layout)."""
    import skops.io as sio
    from robofdc.robots.modelfile import model_document
    members: dict[str, bytes] = {}
    nominal = next(iter(model.observers.values())).nominal
    members["nominal.json"] = json.dumps(model_document(
        nominal, model.manifest["robot"]), indent=1).encode("utf-8")
    if model.network is not None:
        members["network.npz"] = _npz_bytes(
            {f.name: getattr(model.network, f.name) for f in fields(model.network)})
    members["reference.npz"] = _npz_bytes(model.reference)
    if model.energy_scale:
        members["calibration.json"] = json.dumps({"energy_scale": {
            k: np.asarray(v, dtype=float).tolist() for k, v in model.energy_scale.items()}},
            indent=1).encode("utf-8")
    for name in model.manifest["observers"]:
        members[f"svm/{name}.skops"] = sio.dumps(model.classifiers[name])
    manifest = dict(model.manifest)
    manifest["members"] = {k: hashlib.sha256(v).hexdigest() for k, v in members.items()}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("manifest.json", json.dumps(manifest, indent=1, sort_keys=True))
        for k, v in members.items():
            zf.writestr(k, v)
    return buf.getvalue()


def save_model(model: DiagnosisModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` atomically (temporary name, then rename)."""
    from robofdc.io import atomic_outputs
    blob = model_to_bytes(model)
    with atomic_outputs() as outs:
        outs.path(path).write_bytes(blob)
    return Path(path)


# --- reading ---------------------------------------------------------------------------

def _refuse(path: Any, what: str) -> ConfigError:
    return bad("--load-model", "a robofdc model file (robofdc diagnose --save-model)",
               f"{path}: {what}")


def load_classifier_bytes(data: bytes, where: str):
    """A skops-serialised classifier, refused unless every type in it is trusted.

    Raises
    ------
    ConfigError
        Untrusted types (nothing is loaded then) or a malformed skops file.
    """
    import skops.io as sio
    trusted = TRUSTED_TYPES
    try:
        untrusted = [t for t in sio.get_untrusted_types(data=data) if t not in trusted]
    except Exception as exc:  # skops raises many kinds on a malformed file
        raise ConfigError(f"{where}: expected a skops file, got an unreadable one "
                          f"({type(exc).__name__})") from None
    if untrusted:
        raise ConfigError(f"{where}: expected only the trusted types {list(trusted)}, "
                          f"got {untrusted}")
    try:
        return sio.loads(data, trusted=list(trusted))
    except Exception as exc:
        raise ConfigError(f"{where}: expected a loadable skops file, got "
                          f"{type(exc).__name__}") from None


def _is_svm_pipeline(clf: Any) -> bool:
    """``clf`` has the structure :func:`robofdc.classify.make_svm` builds."""
    from sklearn.multiclass import OneVsOneClassifier
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    from robofdc.classify import LogEnergy, NystroemSVC
    steps = getattr(clf, "steps", None)
    return (type(clf) is Pipeline and isinstance(steps, list) and len(steps) == 3
            and [type(s[1]) for s in steps[:2]] == [LogEnergy, StandardScaler]
            and type(steps[2][1]) in (OneVsOneClassifier, NystroemSVC))


def _load_npz(data: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        return {k: np.asarray(npz[k]) for k in npz.files}


def _check_manifest(m: Any, path: Any) -> dict:
    if not isinstance(m, dict):
        raise _refuse(path, "manifest.json is not a JSON object")
    if m.get("format") != MODEL_FORMAT:
        raise _refuse(path, f"manifest format {m.get('format')!r}")
    if m.get("format_version") not in READ_VERSIONS:
        raise _refuse(path, f"format_version {m.get('format_version')!r} "
                      f"(this robofdc reads {list(READ_VERSIONS)})")
    spec = {"kernel": str, "classes": list, "features": list, "observers": list,
            "default_observer": str, "n_joints": int, "rate_hz": (int, float),
            "dt_s": (int, float), "window_ticks": int, "hop_ticks": int,
            "warmup_ticks": int, "config_toml": str, "members": dict}
    for key, typ in spec.items():
        if not isinstance(m.get(key), typ) or isinstance(m.get(key), bool):
            raise _refuse(path, f"manifest field {key!r} missing or of the wrong type")
    names = m["observers"]
    if not names or not all(isinstance(n, str) and n.isidentifier() for n in names):
        raise _refuse(path, "manifest observers are not names")
    if m["default_observer"] not in names:
        raise _refuse(path, f"default_observer {m['default_observer']!r} not among {names}")
    if min(m["window_ticks"], m["hop_ticks"], m["n_joints"]) < 1 or m["warmup_ticks"] < 0 \
            or not m["dt_s"] > 0:
        raise _refuse(path, "manifest time base out of range")
    return m


def load_model(path: str | Path) -> DiagnosisModel:
    """Read a model written by :func:`save_model`; refuse anything else.

    Raises
    ------
    ConfigError
        One line naming the file and the problem: not a model container (a pickle,
        a truncated or corrupted file), unexpected or missing members, a checksum
        mismatch, an untrusted type in a classifier, an inconsistent manifest.
    """
    from robofdc.config import build_sections, scenario_from_sections
    from robofdc.diagnosis import config_schema
    from robofdc.observers import ObserverGains, TorqueNetwork, observer_bank
    from robofdc.config import as_dict
    from robofdc.robots.modelfile import model_from_document
    from robofdc.scenario import ModelMismatch, build_models
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_MODEL_BYTES:
            raise _refuse(p, f"{size} bytes (more than {MAX_MODEL_BYTES})")
        blob = p.read_bytes()
    except FileNotFoundError:
        raise bad("--load-model", "an existing model file", str(p)) from None
    except IsADirectoryError:
        raise bad("--load-model", "a model file, not a directory", str(p)) from None
    except OSError as exc:
        raise _refuse(p, f"unreadable ({type(exc).__name__})") from None
    try:
        with zipfile.ZipFile(io.BytesIO(blob)) as zf:
            infos = zf.infolist()
            if sum(i.file_size for i in infos) > MAX_MODEL_BYTES:
                raise _refuse(p, "members too large")
            members = {i.filename: zf.read(i) for i in infos}
    except ConfigError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError,
            NotImplementedError, RuntimeError) as exc:
        raise _refuse(p, f"not a valid container ({type(exc).__name__}: "
                      f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    if "manifest.json" not in members:
        raise _refuse(p, "no manifest.json")
    try:
        manifest = json.loads(members.pop("manifest.json").decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise _refuse(p, "manifest.json is not valid JSON") from None
    manifest = _check_manifest(manifest, p)
    names = manifest["observers"]
    expected = {"reference.npz"} | {f"svm/{n}.skops" for n in names}
    if "network.npz" in manifest["members"]:
        expected.add("network.npz")
    if manifest["format_version"] >= 2:
        expected.add("nominal.json")
    if "calibration.json" in manifest["members"]:
        expected.add("calibration.json")
    if set(manifest["members"]) != expected or set(members) != expected:
        raise _refuse(p, f"members {sorted(members)}, manifest lists "
                      f"{sorted(manifest['members'])}, expected {sorted(expected)}")
    for k, v in members.items():
        if hashlib.sha256(v).hexdigest() != manifest["members"][k]:
            raise _refuse(p, f"{k} does not match its checksum")
    try:
        ref = _load_npz(members["reference.npz"])
        net_arrays = _load_npz(members["network.npz"]) if "network.npz" in members else None
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise _refuse(p, f"unreadable array member ({type(exc).__name__})") from None
    n_feat = 2 * manifest["n_joints"]
    if set(ref) != set(names) or any(a.shape != (n_feat,) or not np.all(a > 0)
                                     for a in ref.values()):
        raise _refuse(p, f"reference.npz: expected one positive ({n_feat},) array per observer")
    energy_scale = None
    if "calibration.json" in members:
        try:
            cal = json.loads(members["calibration.json"].decode("utf-8"))
            energy_scale = {k: np.asarray(v, dtype=float) for k, v in cal["energy_scale"].items()}
        except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError,
                AttributeError):
            raise _refuse(p, "calibration.json is not an energy_scale document") from None
        if not set(energy_scale) <= set(names) or any(
                a.shape != (n_feat,) or not np.all(np.isfinite(a) & (a > 0))
                for a in energy_scale.values()):
            raise _refuse(p, f"calibration.json: expected positive ({n_feat},) factors of "
                          "the model's observers")
    network = None
    if net_arrays is not None:
        want = [f.name for f in fields(TorqueNetwork)]
        if sorted(net_arrays) != sorted(want):
            raise _refuse(p, f"network.npz: expected arrays {want}")
        network = TorqueNetwork(**net_arrays)  # checks shapes, finiteness (ConfigError)
    classifiers = {n: load_classifier_bytes(members[f"svm/{n}.skops"],
                                          f"--load-model: {p}: svm/{n}.skops")
                   for n in names}
    for n, clf in classifiers.items():
        classes = getattr(clf, "classes_", None)
        if not _is_svm_pipeline(clf):
            raise _refuse(p, f"classifier {n} is not LogEnergy -> StandardScaler -> "
                          "OneVsOneClassifier or NystroemSVC")
        if (getattr(clf, "n_features_in_", None) != n_feat or classes is None
                or len(classes) > len(manifest["classes"])
                or not np.all(np.isin(classes, np.arange(len(manifest["classes"]))))):
            raise _refuse(p, f"classifier {n} does not fit {n_feat} features and "
                          f"classes {manifest['classes']}")
    try:
        doc = tomllib.loads(manifest["config_toml"])
    except tomllib.TOMLDecodeError as exc:
        raise _refuse(p, f"config_toml: {exc}") from None
    try:
        sections = build_sections(doc, config_schema())
        scenario = scenario_from_sections(sections)
    except ConfigError as exc:
        raise _refuse(p, f"config_toml: {exc}") from None
    if abs(scenario.simulation.dt - manifest["dt_s"]) > 1e-12 * manifest["dt_s"]:
        raise _refuse(p, "config_toml rate differs from the manifest's dt_s")
    try:
        plant, nominal = build_models(replace(scenario, model=ModelMismatch(
            **{**as_dict(scenario.model), "source": "scaled", "file": ""})))
        if "nominal.json" in members:
            nominal = model_from_document(json.loads(members["nominal.json"].decode("utf-8")),
                                          plant, f"{p}: nominal.json")
    except (ConfigError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _refuse(p, f"its robot or nominal model: {exc}") from None
    if nominal.n_joints != manifest["n_joints"]:
        raise _refuse(p, f"n_joints {manifest['n_joints']} (the robot has {nominal.n_joints})")
    gains = sections.get("observers") or ObserverGains()
    if manifest["format_version"] == 1 and "residual_cutoff" not in doc.get("observers", {}):
        # format 1 observers reported the first-order torque residual: the classifiers
        # of such a file were trained on it
        gains = replace(gains, residual_cutoff=0.0)
    if "rest_hold_speed" not in doc.get("observers", {}):
        # written before the stick-aware residual: its classifiers saw residuals never held
        gains = replace(gains, rest_hold_speed=0.0)
    bank = observer_bank(nominal, network, gains)
    unknown = [n for n in names if n not in bank]
    if unknown:
        raise _refuse(p, f"unknown observers {unknown}")
    observers = {n: bank[n] for n in names}
    return DiagnosisModel(manifest, observers, classifiers, ref, network, energy_scale)
