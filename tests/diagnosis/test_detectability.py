"""Detectability of actuator faults against their size: the runs and windows drawn, the
result's form, its determinism, and that it grows with the fault size for a detector
that sees the fault."""

import json
from dataclasses import replace

import numpy as np
import pytest

from robofdc.classify import make_svm
from robofdc.config import build_sections, scenario_from_sections
from robofdc.control import baseline_controller
from robofdc.diagnosis import config_schema, generate_dataset
from robofdc.diagnosis.detectability import (DEFAULT_SIZES_NM, detectability,
                                             detectability_design, detectability_figure,
                                             format_detectability)
from robofdc.errors import ConfigError
from robofdc.scenario import build_models
from robofdc.trajectory import ReferenceBatch

# Runs long enough for the identification of the nominal model (its residuals are then
# small enough for a fault of a few N*m to stand out); windows after the observers'
# start-up transient; data-set runs end at onset_max_s + window_s.
SMALL = {"simulation": {"duration_s": 3.0}, "model": {"source": "identified"},
         "diagnosis": {"window_s": 0.3, "hop_s": 0.005, "warmup_s": 0.8,
                       "onset_min_s": 0.9, "onset_max_s": 1.1, "min_fault_s": 0.1,
                       "min_runs_per_class": 3, "nn_train_runs": 2, "nn_train_samples": 500,
                       "figures": False}}
SEED = 3


def _setup(**diagnosis):
    doc = {k: dict(v) for k, v in SMALL.items()}
    doc["diagnosis"].update(diagnosis)
    sections = build_sections(doc, config_schema())
    return scenario_from_sections(sections), sections["diagnosis"]


@pytest.fixture(scope="module")
def trained():
    """A small data set, its observers, an SVM per observer, the plant and the
    data set's controller (on the identified nominal model the observers use)."""
    sc, st = _setup()
    data = generate_dataset(sc, st, 400, SEED, extras=False)
    svms = {n: make_svm("linear").fit(X, data.label) for n, X in data.features.items()}
    plant, _ = build_models(sc)
    controller = baseline_controller(sc, data.observers["VSO"].nominal)
    return sc, st, data, svms, plant, controller


class TorqueThreshold:
    """Stand-in classifier: ``actuator`` iff some joint's torque energy exceeds its
    threshold, else ``normal``."""

    def __init__(self, h):
        self.h = np.asarray(h)

    def predict(self, X):
        n = X.shape[1] // 2
        return np.where((X[:, n:] > self.h).any(axis=1), 1, 0)


def test_design_draws_actuator_faults_of_each_size_and_their_onset_windows():
    sc, st = _setup()
    d = detectability_design(sc, st, SEED)
    k, sizes, joints = 4, DEFAULT_SIZES_NM, st.fault_joints
    assert d.sizes_Nm == sizes and d.joints == joints
    assert len(d.specs) == len(sizes) * len(joints) * k
    mag = np.array([abs(s.actuator_Nm) for s in d.specs])
    np.testing.assert_allclose(mag, np.asarray(sizes)[d.size_index])
    assert all(s.kind == "actuator" and s.joint == (joints[j],)
               for s, j in zip(d.specs, d.joint_index))
    # every (size, joint) cell has k runs; every size has faults of both signs
    cells = np.bincount(d.size_index * len(joints) + d.joint_index)
    assert cells.tolist() == [k] * (len(sizes) * len(joints))
    sign = np.sign([s.actuator_Nm for s in d.specs])
    for i in range(len(sizes)):
        assert set(sign[d.size_index == i]) == {-1.0, 1.0}
    onset = np.array([s.onset_s for s in d.specs])
    assert onset.min() >= st.onset_min_s and onset.max() <= st.onset_max_s
    assert np.ptp(onset) > 0.5 * (st.onset_max_s - st.onset_min_s)
    # the windows: each holds its run's onset and at least min_fault_s of fault
    rate = sc.simulation.rate_hz
    window, _, warm = st.ticks(rate)
    on = np.ceil(onset * rate - 1e-9).astype(int)[d.run]
    assert d.window == window
    assert np.all(d.start <= on) and np.all(on <= d.start + window - st.fault_ticks(rate))
    assert np.all(d.start >= warm) and np.all(d.start + window <= d.run_steps[d.run])
    # every onset window on the hop grid after the warm-up, at most 25 of them
    window, hop, warm = st.ticks(rate)
    on_run = np.ceil(onset * rate - 1e-9).astype(int)
    grid = np.arange(warm, on_run.max() + 1, hop)
    onset_windows = np.array([np.sum((grid <= t) & (t <= grid + window - st.fault_ticks(rate)))
                              for t in on_run])
    assert onset_windows.max() == 41 and onset_windows.min() < 25  # some runs have fewer
    per_run = np.bincount(d.run, minlength=len(d.specs))
    np.testing.assert_array_equal(per_run, np.minimum(onset_windows, 25))
    assert all(np.unique(d.start[d.run == r]).size == per_run[r] for r in range(len(d.specs)))
    # a function of the seed; varied motion: one reference per run
    again = detectability_design(sc, st, SEED)
    assert again.specs == d.specs and np.array_equal(again.start, d.start)
    assert detectability_design(sc, st, SEED + 1).specs != d.specs
    assert isinstance(d.references, ReferenceBatch) and d.references.n_runs == len(d.specs)
    assert np.ptp(d.references.amplitude_scale) > 0
    sc_fixed, st_fixed = _setup(motion="fixed")
    assert detectability_design(sc_fixed, st_fixed, SEED).references is sc_fixed.trajectory


def test_result_form_and_determinism_with_trained_svms(trained, tmp_path):
    sc, st, data, svms, plant, controller = trained
    st2 = replace(st, fault_joints=(2, 5))
    sizes = (0.05, 0.2, 5.0)

    def run():
        return detectability(sc, st2, data.observers, svms, plant, controller, SEED,
                             sizes_Nm=sizes, runs_per_cell=2, windows_per_run=5)

    r = run()
    assert set(r) == {"sizes_Nm", "joints", "runs_per_cell", "windows", "trained_actuator_Nm",
                      "observers"}
    assert r["sizes_Nm"] == list(sizes) and r["joints"] == [2, 5] and r["runs_per_cell"] == 2
    assert r["windows"] == 3 * 2 * 2 * 5
    assert r["trained_actuator_Nm"] == abs(sc.fault.actuator_Nm)
    assert list(r["observers"]) == list(data.observers)
    for o in r["observers"].values():
        assert set(o) == {"actuator", "detected"}
        a, det = np.array(o["actuator"]), np.array(o["detected"])
        assert a.shape == det.shape == (2, 3)
        assert np.all((a >= 0) & (a <= 1)) and np.all(det >= a - 1e-12) and np.all(det <= 1)
        # 10 windows per cell: shares are multiples of a tenth
        np.testing.assert_allclose(det * 10, np.round(det * 10), atol=1e-9)
    assert json.loads(json.dumps(r)) == r
    assert run() == r  # same seed, same result
    text = format_detectability(r)
    assert len(text.splitlines()) == 3 + 2 * 3 and "ANHVSO" in text
    detectability_figure(r, tmp_path / "detectability.png")
    assert (tmp_path / "detectability.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_share_detected_grows_with_the_fault_size(trained):
    """A torque-energy threshold on the VSO (10 x the largest fault-free window energy
    of each joint in the data set) misses 0.05 N*m faults, sees 5 N*m ones, and the
    share in between grows with the size: windows taken before the onset, or a size
    that is not the fault's, break it."""
    sc, st, data, svms, plant, controller = trained
    X = data.features["VSO"]
    n = X.shape[1] // 2
    h = 10.0 * X[data.label == 0, n:].max(axis=0)
    r = detectability(sc, st, data.observers, {"VSO": TorqueThreshold(h)}, plant, controller,
                      SEED, runs_per_cell=3, windows_per_run=10)
    assert list(r["observers"]) == ["VSO"]  # observers without a classifier: not scored
    det = np.array(r["observers"]["VSO"]["detected"])
    np.testing.assert_array_equal(det, r["observers"]["VSO"]["actuator"])
    mean = det.mean(axis=0)  # over the joints, per size
    assert mean[0] <= 0.1, mean
    assert mean[-1] >= 0.95 and det[:, -1].min() >= 0.8, det[:, -1]
    assert np.all(np.diff(mean) >= -0.05), mean
    assert mean[-1] - mean[0] >= 0.85


def test_refuses_bad_arguments(trained):
    sc, st, data, svms, plant, controller = trained
    with pytest.raises(ConfigError, match="classifiers"):
        detectability(sc, st, data.observers, {"XSO": svms["VSO"]}, plant, controller, 0)
    with pytest.raises(ConfigError, match="classifiers"):
        detectability(sc, st, data.observers, {}, plant, controller, 0)
    with pytest.raises(ConfigError, match="sizes_Nm"):
        detectability_design(sc, st, 0, sizes_Nm=(0.1, -1.0))
    with pytest.raises(ConfigError, match="sizes_Nm"):
        detectability_design(sc, st, 0, sizes_Nm=())
    with pytest.raises(ConfigError, match="runs_per_cell"):
        detectability_design(sc, st, 0, runs_per_cell=0)
    with pytest.raises(ConfigError, match="windows_per_run"):
        detectability_design(sc, st, 0, windows_per_run=0)
    with pytest.raises(ConfigError, match="references"):
        detectability_design(sc, st, 0, references=sc.trajectory.draw(0, 3))
    with pytest.raises(ConfigError, match="fault_joints"):
        detectability(sc, replace(st, fault_joints=(7,)), data.observers, svms, plant,
                       controller, 0)
