"""A saved model calibrated on the robot it meets (``robofdc.calibration``,
``diagnose --calibrate`` / ``--healthy``), on logs of simulators robofdc did not write:
MuJoCo (another integrator, friction as a constraint, a +3 % mass error, its own
controller gains) and roboticstoolbox's PUMA 560 (its own dynamics, PD + gravity).

The model is ``tests/data/foreign/default-40k.rfdc``: ``robofdc diagnose --samples
40000 --save-model`` with every default (its README). Its own test set's normal windows
are called normal at 86.9 % (ANHVSO, linear SVM), the bound the foreign figures are
read against.
"""

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from robofdc.calibration import CalibrationSettings, calibrate, stretch_energies
from robofdc.cli import main
from robofdc.errors import ConfigError
from robofdc.faults import FaultSpec
from robofdc.io import read_table
from robofdc.persist import load_model
from robofdc.scenario import Scenario

MODEL = Path(__file__).resolve().parents[1] / "data" / "foreign" / "default-40k.rfdc"
N_STEPS = 4500  # 2 s of calibration, 2.5 s scored
ONSET = 3.5  # every joint slides around it on the base reference (joint 5 reverses at 3.05 s)
CAL = 2.0


def _noise():
    sc = Scenario()
    return sc, sc.noise.position_std[:6], sc.noise.torque_std[:6]


@pytest.fixture(scope="module")
def mujoco_logs(tmp_path_factory):
    """MuJoCo runs of the base reference: healthy, 0.2 N*m on joint 5, 0.015 deg on
    joint 2 (onset 3 s), and 0.2 N*m on joint 2 from 1.4 s (inside the stretch)."""
    pytest.importorskip("mujoco")
    from robofdc.control.ctc import ComputedTorquePID
    from robofdc.engines.mujoco import build
    from robofdc.engines.mujoco_loop import simulate_mujoco, write_log
    from robofdc.robots import puma560
    d = tmp_path_factory.mktemp("mujoco_logs")
    sc, pos_std, tau_std = _noise()
    mj = build(puma560().scaled(mass=1.03, inertia=1.03))
    faults = {"healthy": None,
              "act5": FaultSpec(kind="actuator", onset_s=ONSET, joint=(5,), actuator_Nm=0.2),
              "sen2": FaultSpec(kind="sensor", onset_s=ONSET, joint=(2,), sensor_deg=0.015),
              "early": FaultSpec(kind="actuator", onset_s=1.4, joint=(2,), actuator_Nm=0.2)}
    out = {}
    for name, fault in faults.items():
        ctl = ComputedTorquePID(mj.robot.scaled(friction=False), bandwidth_rad_s=20.0)
        res = simulate_mujoco(mj, ctl, sc.trajectory, n_steps=N_STEPS, fault=fault, seed=7,
                              position_std=pos_std, torque_std=tau_std)
        write_log(d / f"{name}.parquet", res, mj)
        out[name] = d / f"{name}.parquet"
    return out


@pytest.fixture(scope="module")
def rtb_logs(tmp_path_factory):
    """roboticstoolbox runs of a reference-family member: healthy and 0.2 N*m on joint 5."""
    pytest.importorskip("roboticstoolbox")
    import pyarrow as pa
    import pyarrow.parquet as pq

    from robofdc.engines.rtb_loop import simulate_rtb
    d = tmp_path_factory.mktemp("rtb_logs")
    sc, pos_std, tau_std = _noise()
    ref = sc.trajectory.draw(123, 1)
    out = {}
    for name, fault in {"healthy": None, "act5": FaultSpec(
            kind="actuator", onset_s=ONSET, joint=(5,), actuator_Nm=0.2)}.items():
        cols = simulate_rtb(ref, n_steps=N_STEPS, fault=fault, seed=11,
                            position_std=pos_std, torque_std=tau_std)
        pq.write_table(pa.table(cols), d / f"{name}.parquet")
        out[name] = d / f"{name}.parquet"
    return out


def _diagnose(tmp_path, log, *extra):
    out = tmp_path / f"pred-{log.stem}-{len(list(tmp_path.iterdir()))}"
    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(["diagnose", "--load-model", str(MODEL), "--input", str(log),
                   "--out", str(out), *extra])
    assert rc == 0
    p, meta = read_table(out / "predictions.parquet")
    return {k: np.asarray(v) for k, v in p.items()}, meta


def _normal_share(p, until=None):
    keep = ~p["calibration"]
    if until is not None:
        keep &= p["t_end_s"] <= until + 1e-9
    return float(np.mean(p["class"][keep] == "normal"))


def _onset_share(p, kind, joint):
    """Windows holding the onset with at least 0.1 s of fault (the training's labels)."""
    keep = (p["t_start_s"] < ONSET) & (p["t_end_s"] - ONSET >= 0.1 - 1e-9)
    return float(np.mean((p["class"][keep] == kind) & (p["joint"][keep] == joint)))


def test_mujoco_healthy_log_is_normal_only_after_calibration(tmp_path, mujoco_logs):
    raw, _ = _diagnose(tmp_path, mujoco_logs["healthy"])
    cal, meta = _diagnose(tmp_path, mujoco_logs["healthy"], "--calibrate", str(CAL))
    # the +3 % masses leave ~0.9 N*m on joint 2: uncalibrated, every window is a fault
    assert _normal_share(raw) < 0.05
    assert _normal_share(cal) >= 0.85
    assert cal["calibration"].any() and not cal["calibration"][cal["t_start_s"] >= CAL].any()
    import json
    rep = json.loads(meta["robofdc.calibration"])
    assert rep["nominal_refitted"]
    assert rep["torque_rms_after_Nm"][1] < 0.1 * rep["torque_rms_before_Nm"][1]


def test_mujoco_onsets_found_after_calibration(tmp_path, mujoco_logs):
    act, _ = _diagnose(tmp_path, mujoco_logs["act5"], "--calibrate", str(CAL))
    sen, _ = _diagnose(tmp_path, mujoco_logs["sen2"], "--calibrate", str(CAL))
    assert _normal_share(act, until=ONSET) >= 0.85
    assert _onset_share(act, "actuator", 5) >= 0.9
    assert _onset_share(sen, "sensor", 2) >= 0.5


def test_rtb_log_calibrated(tmp_path, rtb_logs):
    raw, _ = _diagnose(tmp_path, rtb_logs["healthy"])
    cal, _ = _diagnose(tmp_path, rtb_logs["healthy"], "--calibrate", str(CAL))
    act, _ = _diagnose(tmp_path, rtb_logs["act5"], "--calibrate", str(CAL))
    # the model already fits this robot (0.90 of these windows normal uncalibrated):
    # calibration must not cost much on the same windows
    late = raw["t_start_s"] >= CAL - 1e-9
    assert _normal_share(cal) >= 0.8
    assert _normal_share(cal) >= _normal_share({k: v[late] for k, v in raw.items()}) - 0.05
    assert _onset_share(act, "actuator", 5) >= 0.9


def test_healthy_log_calibrates_another_run(tmp_path, mujoco_logs):
    p, meta = _diagnose(tmp_path, mujoco_logs["act5"], "--healthy",
                        str(mujoco_logs["healthy"]))
    assert not p["calibration"].any()  # every window of --input is scored
    assert "whole of" in meta["robofdc.calibration"]
    assert _normal_share(p, until=ONSET) >= 0.9
    assert _onset_share(p, "actuator", 5) >= 0.9


def _cli(args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(args)
    return rc, err.getvalue().strip().splitlines()


@pytest.mark.parametrize("extra, needle", [
    (["--calibrate", "1.0"], "--calibrate: expected a fault-free stretch of at least 1.5 s"),
    (["--calibrate", "-1"], "--calibrate: expected a positive duration"),
    (["--calibrate", "4.4"], "--calibrate: expected runs longer than the stretch"),
    (["--calibrate", "2", "--healthy", "x.parquet"], "--healthy: expected no --calibrate"),
])
def test_bad_calibration_refused_with_one_line(tmp_path, mujoco_logs, extra, needle):
    out = tmp_path / "out"
    rc, lines = _cli(["diagnose", "--load-model", str(MODEL), "--input",
                      str(mujoco_logs["healthy"]), "--out", str(out), *extra])
    assert rc == 2 and len(lines) == 1 and needle in lines[0], lines
    assert not out.exists()


def test_a_fault_in_the_stretch_is_refused(tmp_path, mujoco_logs):
    out = tmp_path / "out"
    rc, lines = _cli(["diagnose", "--load-model", str(MODEL), "--input",
                      str(mujoco_logs["early"]), "--out", str(out), "--calibrate", str(CAL)])
    assert rc == 2 and len(lines) == 1 and "a fault in the stretch" in lines[0], lines
    assert not out.exists()


def test_calibrate_needs_a_loaded_model(tmp_path):
    rc, lines = _cli(["diagnose", "--calibrate", "2", "--out", str(tmp_path / "o")])
    assert rc == 2 and "--calibrate: expected only with --load-model" in lines[0]


def test_level_corrected_beyond_its_band_only(mujoco_logs):
    from robofdc.logs import read_columns, validate_log
    model = load_model(MODEL)
    run = validate_log(read_columns(mujoco_logs["healthy"]), n_joints=6, dt=model.dt,
                       min_steps=model.warmup + model.window, where="log")[0]
    k = int(CAL / model.dt)
    cal = calibrate(model, [(run.position[:k], run.torque[:k])], observers=["ANHVSO"])
    E = stretch_energies(cal.model, "ANHVSO", [(run.position[:k], run.torque[:k])])
    ratio = model.reference["ANHVSO"] / np.median(E, axis=0)
    c = cal.model.energy_scale["ANHVSO"]
    band = np.repeat([1.25, 2.0], 6)
    inside = np.abs(np.log(ratio)) <= np.log(band)
    np.testing.assert_array_equal(c[inside], 1.0)
    np.testing.assert_allclose(c[~inside], ratio[~inside], rtol=1e-12)
    # without the band the stretch's level is the reference exactly
    full = calibrate(model, [(run.position[:k], run.torque[:k])], CalibrationSettings(
        level_band_position=1.0, level_band_torque=1.0), observers=["ANHVSO"])
    med = np.median(E * full.model.energy_scale["ANHVSO"], axis=0)
    np.testing.assert_allclose(med, model.reference["ANHVSO"], rtol=1e-9)
    # the loaded model is untouched
    assert model.energy_scale is None
    assert cal.model.observers["ANHVSO"].nominal is not model.observers["ANHVSO"].nominal


def test_a_refit_that_does_not_predict_held_out_ticks_is_not_kept(mujoco_logs):
    """With the held-out gain demanded out of reach, the model's nominal is kept."""
    from robofdc.logs import read_columns, validate_log
    model = load_model(MODEL)
    run = validate_log(read_columns(mujoco_logs["healthy"]), n_joints=6, dt=model.dt,
                       min_steps=model.warmup + model.window, where="log")[0]
    k = int(CAL / model.dt)
    s = CalibrationSettings(min_heldout_gain=0.99, max_fault_share=1.0, max_step_Nm=1e3)
    cal = calibrate(model, [(run.position[:k], run.torque[:k])], s, observers=["ANHVSO"])
    assert not cal.report["nominal_refitted"]
    assert cal.report["link_scale"] == [1.0] * 6
    np.testing.assert_allclose(cal.report["torque_rms_after_Nm"],
                               cal.report["torque_rms_before_Nm"])


@pytest.mark.parametrize("field, value", [("min_s", 0.0), ("fit_share", 0.95),
                                          ("max_heldout_loss", 0.5),
                                          ("max_fault_share", 1.5)])
def test_settings_validated(field, value):
    with pytest.raises(ConfigError, match=field):
        CalibrationSettings(**{field: value})


def test_a_ros2_bag_of_the_mujoco_run_diagnoses_exactly_as_its_log(tmp_path, mujoco_logs):
    """The same recording as a ROS 2 bag (sqlite3, joints shuffled per message, a
    gripper joint besides) and as robofdc's Parquet log, both calibrated on 2 s."""
    from test_bags import bag_from_log
    cols, _ = read_table(mujoco_logs["act5"])
    t = np.asarray(cols["t"])
    q = np.stack([np.asarray(cols[f"y{j}"]) for j in range(1, 7)], axis=1)
    tau = np.stack([np.asarray(cols[f"tau_meas{j}"]) for j in range(1, 7)], axis=1)
    bag = bag_from_log(tmp_path / "bag", "sqlite3", t, q, tau, shuffle=True, extra="gripper")
    a, _ = _diagnose(tmp_path, mujoco_logs["act5"], "--calibrate", str(CAL))
    b, _ = _diagnose(tmp_path, bag, "--calibrate", str(CAL))
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_a_noisier_torque_sensor_is_calibrated_away(mujoco_logs):
    """Torque noise x10 (0.1 N*m more): a level shift far beyond the band, which the
    level correction takes back and the nominal model cannot."""
    from robofdc.logs import classify_runs, read_columns, validate_log
    model = load_model(MODEL)
    run = validate_log(read_columns(mujoco_logs["healthy"]), n_joints=6, dt=model.dt,
                       min_steps=model.warmup + model.window, where="log")[0]
    noisy = run._replace(torque=run.torque + np.random.default_rng(3).normal(
        scale=0.1, size=run.torque.shape))
    k = int(CAL / model.dt)
    shares = []
    for level in (False, True):
        cal = calibrate(model, [(noisy.position[:k], noisy.torque[:k])],
                        CalibrationSettings(level=level, max_fault_share=1.0),
                        observers=["ANHVSO"])
        p = classify_runs(cal.model, [noisy], ["ANHVSO"])
        shares.append(np.mean(p["class"][p["t_start_s"] >= CAL] == "normal"))
    # the wrist joints' torque residual is noise; joints 1-3 carry more than 0.1 N*m
    assert np.all(cal.model.energy_scale["ANHVSO"][9:] < 0.5)
    # the level moves back; the spread (kept) stays ten times the trained one
    assert shares[0] < 0.05 and shares[1] >= 0.5, shares


def test_a_calibrated_model_saved_classifies_as_it_did(tmp_path, mujoco_logs):
    """``--healthy H --save-model M2``: the calibrated nominal, network and level factors
    go into M2, and M2 loaded again classifies the log as the calibrated model did."""
    import json
    m2 = tmp_path / "calibrated.rfdc"
    a, _ = _diagnose(tmp_path, mujoco_logs["act5"], "--healthy", str(mujoco_logs["healthy"]),
                     "--save-model", str(m2))
    loaded = load_model(m2)
    assert loaded.manifest["calibration"]["stretch"].startswith("whole of")
    assert set(loaded.energy_scale) == {"ANHVSO"}
    original = load_model(MODEL)
    assert not np.array_equal(loaded.observers["ANHVSO"].nominal.params.mass,
                              original.observers["ANHVSO"].nominal.params.mass)
    out = tmp_path / "again"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["diagnose", "--load-model", str(m2), "--input",
                     str(mujoco_logs["act5"]), "--out", str(out)]) == 0
    b, meta = read_table(out / "predictions.parquet")
    for k in ("class", "joint", "t_start_s", *[c for c in a if c.startswith("E_")]):
        np.testing.assert_array_equal(a[k], np.asarray(b[k]), err_msg=k)
    assert "energy_scale" in json.loads(meta["robofdc.predictions"])["energies"]


def test_a_loaded_model_is_saved_only_calibrated(tmp_path, mujoco_logs):
    out = tmp_path / "out"
    rc, lines = _cli(["diagnose", "--load-model", str(MODEL), "--input",
                      str(mujoco_logs["healthy"]), "--out", str(out), "--save-model",
                      str(tmp_path / "m.rfdc")])
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("robofdc: error: --save-model")
    assert not out.exists() and not (tmp_path / "m.rfdc").exists()
