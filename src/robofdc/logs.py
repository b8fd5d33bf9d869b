"""Recorded logs in, window-by-window diagnosis out (``robofdc diagnose --load-model``).

Log schema (Parquet ``.parquet`` or CSV ``.csv`` with a header row), one row per
sample:

========================= ====== ==================================================
column                    unit   meaning
========================= ====== ==================================================
``t``                     s      sample time, strictly increasing, uniform at the
                                 model's rate (each interval within
                                 :data:`DT_RTOL` of ``1 / rate_hz``)
``q1`` .. ``q6``          rad    measured joint positions (encoders)
``tau1`` .. ``tau6``      N*m    joint torques the observers read
``run`` (optional)        -      integer id: rows of several recordings in one file;
                                 each run is validated and classified on its own
========================= ====== ==================================================

A ROS bag (a ROS 1 ``.bag`` file, or a ROS 2 bag directory holding ``metadata.yaml``)
is read by :mod:`robofdc.bags`: ``sensor_msgs/msg/JointState`` position and effort,
joints matched by name to the model's robot, linearly resampled to the model's rate
from the first stamp; it gives the plain schema (``t``, ``q1..qn``, ``tau1..n``).

Files written by ``robofdc simulate`` are accepted as they are: there ``q*`` is the
*true* position and ``y*`` the measured one, ``tau*`` the commanded and
``tau_meas*`` the measured torque. So positions are read from ``y1..yn`` when all of
them are present (else ``q1..qn``) and torques from ``tau_meas1..n`` when all are
present (else ``tau1..n``). Other columns are ignored. ``n`` is the model's joint count
(6 for the PUMA 560); a position or torque column numbered above ``n`` is refused.

Classification, per run: the model's observers run offline over ``(positions,
torques)`` from the first sample (:func:`robofdc.sim.run_observer`); windows of
``window_ticks`` ticks every ``hop_ticks`` ticks, none starting before
``warmup_ticks`` (the observers' start-up transient, as in training), give the 12
residual energies of paper Eq. 23; each observer's stored SVM predicts the class.
The *predicted joint* of a faulty window is
``argmax_j max(E_pos_j / ref_pos_j, E_tau_j / ref_tau_j)`` (joints 1..n) with ``ref``
the model's median fault-free training energy per feature (the isolation rule of
:mod:`robofdc.detection.metrics`, per window); it is 0 when the predicted class is normal.
By default only ANHVSO's classifier is used (the paper's best); ``observers=`` (CLI
``--observer``) picks others or all. A model calibrated on the robot it meets
(:mod:`robofdc.calibration`, ``--calibrate SECONDS`` / ``--healthy LOG``) multiplies the
energies by its ``energy_scale`` before the classifier and the joint rule.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.errors import bad

#: Largest relative deviation of a sampling interval from the model's period.
DT_RTOL = 1e-3
#: Input suffixes read.
LOG_SUFFIXES: tuple[str, ...] = (".parquet", ".csv")
_JOINT_COLUMN = re.compile(r"^(q|y|tau|tau_meas)(\d+)$")


class RecordedRun(NamedTuple):
    """One validated recording.

    Attributes
    ----------
    run : int
        The ``run`` column's value (0 without one).
    t : ndarray of shape (n_steps,)
        Sample times, s.
    position : ndarray of shape (n_steps, n_joints)
        Measured joint positions, rad.
    torque : ndarray of shape (n_steps, n_joints)
        Joint torques, N*m.
    """

    run: int
    t: np.ndarray
    position: np.ndarray
    torque: np.ndarray


def read_columns(path: str | Path, model=None, *, topic: str | None = None,
                 joint_names: str | None = None) -> dict[str, np.ndarray]:
    """Columns of a Parquet or CSV file, or of a ROS bag; unreadable files raise
    ConfigError.

    Parameters
    ----------
    path : str or Path
        ``.parquet``, ``.csv``, a ROS 1 ``.bag`` file or a ROS 2 bag directory (with
        ``metadata.yaml``).
    model : robofdc.persist.DiagnosisModel, optional
        Needed for a bag only: its robot's joint names, its rate (the resampling grid)
        and its window (the longest gap allowed between messages).
    topic, joint_names : str, optional
        Bag only (CLI ``--topic``, ``--joint-names``): see :func:`robofdc.bags.read_bag`.

    Returns
    -------
    dict of str -> ndarray of shape (n_rows,)
        The file's columns; for a bag ``t`` (s), ``q1..qn`` (rad), ``tau1..n`` (N*m).
    """
    from robofdc.bags import is_bag
    p = Path(path)
    if is_bag(p):
        return read_bag_log(p, model, topic=topic, joint_names=joint_names).columns
    return _read_table_columns(p, topic, joint_names)


def read_bag_log(path: str | Path, model, *, topic: str | None = None,
                 joint_names: str | None = None):
    """A ROS bag read against a model (:func:`robofdc.bags.read_bag`).

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file or a ROS 2 bag directory.
    model : robofdc.persist.DiagnosisModel
        Gives the robot's joint names (``joint_names``), the grid (``dt``, s) and the
        longest gap allowed between messages (one window, ``window * dt`` s).
    topic, joint_names : str, optional
        CLI ``--topic`` and ``--joint-names``.

    Returns
    -------
    robofdc.bags.BagLog
    """
    from robofdc.bags import read_bag
    if model is None:
        raise bad("--input", "a model to read a ROS bag with (--load-model)", str(path))
    return read_bag(path, robot_joints=model.joint_names, dt=model.dt,
                    max_gap_s=model.window * model.dt, topic=topic, joint_names=joint_names)


def _read_table_columns(p: Path, topic: str | None, joint_names: str | None
                        ) -> dict[str, np.ndarray]:
    import pyarrow as pa
    for flag, value in (("--topic", topic), ("--joint-names", joint_names)):
        if value is not None:
            raise bad(flag, "a ROS bag --input (a .bag file or a directory holding "
                      "metadata.yaml)", f"{value} with {p}")
    if p.suffix.lower() not in LOG_SUFFIXES:
        raise bad("--input", f"a file ending in {' or '.join(LOG_SUFFIXES)}, a ROS 1 .bag "
                  "file or a ROS 2 bag directory (with metadata.yaml)", str(p))
    if not p.is_file():
        raise bad("--input", "an existing log file", str(p))
    try:
        if p.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq
            table = pq.read_table(p)
        else:
            import pyarrow.csv as pcsv
            table = pcsv.read_csv(p)
    except (pa.ArrowException, OSError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise bad("--input", "a readable Parquet or CSV log", f"{p}: {msg}") from None
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if name in cols:
            raise bad("--input", "unique column names", f"{p}: {name} twice")
        cols[name] = col.to_numpy(zero_copy_only=False)
    return cols


def _numeric(cols: Mapping[str, np.ndarray], name: str, where: str) -> np.ndarray:
    a = cols[name]
    if a.dtype.kind not in "iuf":
        raise bad("--input", f"numbers in column {name}", f"{where}: {a.dtype} values")
    a = np.asarray(a, dtype=np.float64)
    bad_rows = np.flatnonzero(~np.isfinite(a))
    if bad_rows.size:
        raise bad("--input", f"finite values in column {name}",
                  f"{where}: NaN or inf in row {int(bad_rows[0])}")
    return a


def _pick(cols: Mapping[str, np.ndarray], preferred: str, fallback: str, n: int,
          where: str) -> list[str]:
    for prefix in (preferred, fallback):
        names = [f"{prefix}{j}" for j in range(1, n + 1)]
        if all(c in cols for c in names):
            return names
    missing = [f"{fallback}{j}" for j in range(1, n + 1) if f"{fallback}{j}" not in cols]
    raise bad("--input", f"columns {fallback}1..{fallback}{n} (or {preferred}1..{preferred}{n})",
              f"{where}: missing {missing}")


def validate_log(cols: Mapping[str, np.ndarray], *, n_joints: int, dt: float,
                 min_steps: int, where: str = "log") -> list[RecordedRun]:
    """Check a log's columns against a model and split it into runs.

    Parameters
    ----------
    cols : mapping of str -> ndarray of shape (n_rows,)
    n_joints : int
        Joints of the model.
    dt : float
        The model's sample period, s.
    min_steps : int
        Fewest samples per run (warm-up plus one window).
    where : str
        Name of the log in messages.

    Returns
    -------
    list of RecordedRun
        In order of first appearance of each run id.

    Raises
    ------
    ConfigError
        Missing columns, non-numeric or non-finite values, a joint count other than
        ``n_joints``, time not strictly increasing, sampling other than ``dt``, or a
        run shorter than ``min_steps`` samples.
    """
    if "t" not in cols:
        raise bad("--input", "a time column t (s)", f"{where}: columns {sorted(cols)[:20]}")
    extra = sorted({name for name in cols if (m := _JOINT_COLUMN.match(name))
                    and not 1 <= int(m.group(2)) <= n_joints})
    if extra:
        raise bad("--input", f"joint columns numbered 1..{n_joints} (the model's joints)",
                  f"{where}: {extra}")
    pos_names = _pick(cols, "y", "q", n_joints, where)
    tau_names = _pick(cols, "tau_meas", "tau", n_joints, where)
    if len(cols["t"]) < min_steps:
        raise bad("--input", f"at least {min_steps} samples (warm-up + one window)",
                  f"{where}: {len(cols['t'])} samples")
    t = _numeric(cols, "t", where)
    pos = np.stack([_numeric(cols, c, where) for c in pos_names], axis=-1)
    tau = np.stack([_numeric(cols, c, where) for c in tau_names], axis=-1)
    if "run" in cols:
        run = _numeric(cols, "run", where)
        if np.any(run != np.round(run)):
            raise bad("--input", "integer run ids", f"{where}: non-integer run values")
        run = run.astype(np.int64)
        _, first = np.unique(run, return_index=True)
        ids = run[np.sort(first)]
    else:
        run = np.zeros(t.shape[0], dtype=np.int64)
        ids = np.zeros(1 if t.size else 0, dtype=np.int64)
    out = []
    for r in ids:
        rows = np.flatnonzero(run == r)
        name = f"{where} run {int(r)}" if "run" in cols else where
        if rows.size < min_steps:
            raise bad("--input", f"at least {min_steps} samples per run (warm-up + one window)",
                      f"{name}: {rows.size} samples")
        tr = t[rows]
        d = np.diff(tr)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0])
            raise bad("--input", "strictly increasing time t",
                      f"{name}: t[{k + 1}] = {tr[k + 1]!r} after t[{k}] = {tr[k]!r}")
        off = np.abs(d - dt) > DT_RTOL * dt
        if np.any(off):
            k = int(np.flatnonzero(off)[0])
            raise bad("--input", f"uniform sampling at the model's {1.0 / dt:g} Hz "
                      f"(interval {dt:g} s)", f"{name}: interval {d[k]!r} s at row {k + 1}")
        out.append(RecordedRun(int(r), tr, pos[rows], tau[rows]))
    return out


def classify_runs(model, runs: Sequence[RecordedRun], observers: Sequence[str] | None = None,
                  *, stretch_s: float = 0.0) -> dict[str, np.ndarray]:
    """Predicted class and joint of every window of every run.

    Parameters
    ----------
    model : robofdc.persist.DiagnosisModel
    runs : sequence of RecordedRun
        Validated by :func:`validate_log`.
    observers : sequence of str, optional
        Observers whose classifiers predict; default the model's ``default_observer``.
    stretch_s : float
        Length of each run's calibration stretch, s (``--calibrate``; 0: none).

    Returns
    -------
    dict of str -> ndarray of shape (n_rows,)
        One row per (run, observer, window): ``run``, ``observer``, ``window`` (index
        in the run), ``t_start_s``, ``t_end_s`` (s; the window is
        ``[t_start_s, t_end_s)``), ``class_index``, ``class``, ``joint`` (1..n, 0 for
        normal), ``calibration`` (the window starts inside its run's calibration
        stretch) and the ``2 n`` energies (``E_pos1`` .. ``E_taun``; rad^2, (N*m)^2;
        times the model's ``energy_scale`` when it is calibrated).
    """
    from robofdc.calibration import window_energies
    from robofdc.features import feature_names
    names = list(observers) if observers else [model.manifest["default_observer"]]
    for n in names:
        if n not in model.classifiers:
            raise bad("--observer", f"one of {list(model.classifiers)} or all", n)
    classes = np.asarray(model.classes)
    nj = model.n_joints
    parts: dict[str, list] = {k: [] for k in ("run", "observer", "window", "t_start_s",
                                              "t_end_s", "class_index", "class", "joint",
                                              "calibration", "E")}
    for rec in runs:
        for name in names:
            starts, E = window_energies(model, model.observers[name], rec.position,
                                        rec.torque, f"run {rec.run} ({name})")
            if model.energy_scale and name in model.energy_scale:  # a calibrated model
                E = E * model.energy_scale[name]
            cls = np.asarray(model.classifiers[name].predict(E), dtype=np.int64)
            ratio = E / model.reference[name]
            joint = np.argmax(np.maximum(ratio[:, :nj], ratio[:, nj:]), axis=1) + 1
            joint = np.where(cls == 0, 0, joint)
            k = starts.size
            parts["run"].append(np.full(k, rec.run, dtype=np.int64))
            parts["observer"].append(np.full(k, name, dtype=object))
            parts["window"].append(np.arange(k, dtype=np.int32))
            parts["t_start_s"].append(rec.t[starts])
            parts["t_end_s"].append(rec.t[starts] + model.window * model.dt)
            parts["class_index"].append(cls.astype(np.int8))
            parts["class"].append(classes[cls].astype(object))
            parts["joint"].append(joint.astype(np.int8))
            parts["calibration"].append(rec.t[starts] < rec.t[0] + stretch_s - 1e-9)
            parts["E"].append(E)
    cols = {k: np.concatenate(v) for k, v in parts.items() if k != "E"}
    E = np.concatenate(parts["E"])
    for i, f in enumerate(feature_names(nj)):
        cols[f] = E[:, i]
    return cols


def write_predictions(out_dir: str | Path, cols: Mapping[str, np.ndarray],
                      metadata: Mapping[str, str]) -> list[Path]:
    """``DIR/predictions.parquet`` and ``DIR/predictions.csv``, committed together."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    from robofdc.io import atomic_outputs, write_table
    out = Path(out_dir)
    finals = [out / "predictions.parquet", out / "predictions.csv"]
    created = not out.exists()
    try:
        with atomic_outputs() as outs:
            write_table(outs.path(finals[0]), cols, metadata)
            pcsv.write_csv(pa.table({k: pa.array(np.asarray(v)) for k, v in cols.items()}),
                           outs.path(finals[1]))
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # atomic_outputs removed the temporaries; drop our empty dir
        raise
    return finals


def _read_any(path: str | Path, model, topic: str | None, joint_names: str | None):
    """(columns, bag or None) of a Parquet / CSV log or a ROS bag."""
    from robofdc.bags import is_bag
    if is_bag(path):
        bag = read_bag_log(path, model, topic=topic, joint_names=joint_names)
        return bag.columns, bag
    return read_columns(path, topic=topic, joint_names=joint_names), None


def diagnose_log(model_path: str | Path, log_path: str | Path, out_dir: str | Path,
                 observers: Sequence[str] | None = None, *, topic: str | None = None,
                 joint_names: str | None = None, calibrate_s: float | None = None,
                 healthy: str | Path | None = None,
                 save_model: str | Path | None = None) -> dict[str, Any]:
    """Load a model, validate a log, classify it, write the predictions (all or nothing).

    ``log_path`` is a Parquet or CSV log or a ROS bag (``topic`` and ``joint_names``:
    bag only, :func:`robofdc.bags.read_bag`); a bag's topic, stamps, first stamp and
    joint map are recorded in the metadata (``robofdc.input_bag``).

    With ``calibrate_s`` (s) the first ``calibrate_s`` of every run are declared
    fault-free, and with ``healthy`` (a fault-free log of the same robot, any format
    ``log_path`` takes) all of that log is: the model is calibrated on it first
    (:func:`robofdc.calibration.calibrate`; recorded as ``robofdc.calibration``). The
    column ``calibration`` marks the windows that start inside a run's calibration
    stretch: they are reported and not counted. ``save_model`` (with a calibration only)
    writes the calibrated model there, after the predictions (:func:`robofdc.persist.save_model`;
    loaded again, it classifies as the calibrated model did).

    Returns
    -------
    dict
        ``{"runs": n, "windows": n_rows, "observers": [...], "counts": {observer:
        {class: windows}}, "files": [paths], "calibration": report or None}``;
        ``counts`` leave out the calibration windows.
    """
    from robofdc import __version__
    from robofdc.persist import load_model
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise bad("--out", "a directory", str(out))
    if calibrate_s is not None and healthy is not None:
        raise bad("--healthy", "no --calibrate as well (one calibration stretch)", str(healthy))
    if calibrate_s is not None and not (np.isfinite(calibrate_s) and calibrate_s > 0):
        raise bad("--calibrate", "a positive duration in s", calibrate_s)
    if save_model is not None:
        if calibrate_s is None and healthy is None:
            raise bad("--save-model", "--calibrate or --healthy with --load-model (a loaded "
                      "model is saved only calibrated)", str(save_model))
        if Path(save_model).is_dir():
            raise bad("--save-model", "a file path, not a directory", str(save_model))
    model = load_model(model_path)
    if observers is not None and list(observers) == ["all"]:
        observers = list(model.classifiers)
    cols, bag = _read_any(log_path, model, topic, joint_names)
    runs = validate_log(cols, n_joints=model.n_joints, dt=model.dt,
                        min_steps=model.warmup + model.window, where=str(log_path))
    names = list(observers) if observers else [model.manifest["default_observer"]]
    for n in names:
        if n not in model.classifiers:
            raise bad("--observer", f"one of {list(model.classifiers)} or all", n)
    calibration = None
    if calibrate_s is not None or healthy is not None:
        from robofdc.calibration import calibrate
        if calibrate_s is not None:
            k = int(round(calibrate_s / model.dt))
            short = [r for r in runs if r.t.size < k + model.window]
            if short:
                raise bad("--calibrate", "runs longer than the stretch by one window at "
                          "least", f"run {short[0].run}: {short[0].t.size * model.dt:g} s")
            stretches = [(r.position[:k], r.torque[:k]) for r in runs]
        else:
            hcols, _ = _read_any(healthy, model, topic, joint_names)
            hruns = validate_log(hcols, n_joints=model.n_joints, dt=model.dt,
                                 min_steps=model.warmup + model.window, where=str(healthy))
            stretches = [(r.position, r.torque) for r in hruns]
        cal = calibrate(model, stretches, observers=names)
        calibration = {"stretch": (f"first {calibrate_s:g} s of each run"
                                   if calibrate_s is not None else f"whole of {healthy}"),
                       "input": str(log_path if healthy is None else healthy),
                       "model": str(model_path), **cal.report}
        model = replace(cal.model, manifest={**cal.model.manifest, "calibration": calibration})
    pred = classify_runs(model, runs, names, stretch_s=calibrate_s or 0.0)
    scored = ~pred["calibration"]
    counts = {n: {c: int(np.sum(scored & (pred["observer"] == n) & (pred["class"] == c)))
                  for c in model.classes} for n in names}
    meta = {"robofdc.version": __version__, "robofdc.model": str(model_path),
            "robofdc.input": str(log_path),
            "robofdc.predictions": json.dumps({
                "observers": names, "classes": list(model.classes),
                "window_ticks": model.window, "hop_ticks": model.hop,
                "warmup_ticks": model.warmup, "dt_s": model.dt,
                "joint_rule": "argmax_j max(E_pos_j/ref_pos_j, E_tau_j/ref_tau_j); 0 if normal",
                "energies": ("as the classifier saw them: times the calibration's "
                             "energy_scale" if model.energy_scale else "as computed"),
                "units": {"t_start_s": "s", "t_end_s": "s", "E_pos": "rad^2",
                          "E_tau": "(N*m)^2"}})}
    if bag is not None:
        meta["robofdc.input_bag"] = bag.describe()
    if calibration is not None:
        meta["robofdc.calibration"] = json.dumps(calibration)
    blob = None
    if save_model is not None:
        from robofdc.persist import model_to_bytes
        blob = model_to_bytes(model)  # before anything is written: it can still fail
    files = write_predictions(out, pred, meta)
    if blob is not None:
        from robofdc.io import atomic_outputs
        with atomic_outputs() as outs:
            outs.path(save_model).write_bytes(blob)
        files.append(Path(save_model))
    return {"runs": len(runs), "windows": int(pred["run"].size), "observers": names,
            "counts": counts, "files": [str(f) for f in files], "calibration": calibration}


__all__ = ["DT_RTOL", "LOG_SUFFIXES", "RecordedRun", "classify_runs", "diagnose_log",
           "read_bag_log", "read_columns", "validate_log", "write_predictions"]
