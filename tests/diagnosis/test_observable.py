"""Observable fault windows, coverage, per-joint recall and the feature blocks beyond
the paper's energies (robofdc.window_features)."""

import json

import numpy as np
import pytest

from robofdc.diagnosis import DiagnosisSettings
from robofdc.diagnosis.classical import observable_scores
from robofdc.diagnosis.design import observable_windows
from robofdc.diagnosis.evaluation import coverage, recall_by_joint
from robofdc.errors import ConfigError
from robofdc.faults import FaultSpec
from robofdc.window_features import (block_names, parse_feature_set, rest_flags,
                                     window_blocks)
from test_diagnose_cli import TINY, tiny_config  # noqa: F401 (the fixture)

DT = 1e-3


def test_actuator_window_is_observable_only_where_the_faulty_joint_slides():
    # run 0: actuator fault on joint 2 at tick 100; joint 2 rests (v == 0) on 100..159
    # run 1: sensor fault at tick 100; run 2: normal
    qd = np.full((3, 400, 3), 0.3)
    qd[0, 100:160, 1] = 0.0
    specs = [FaultSpec(kind="actuator", joint=(2,), actuator_Nm=1.0, onset_s=0.1),
             FaultSpec(kind="sensor", joint=(1,), sensor_deg=0.1, onset_s=0.1),
             FaultSpec(kind="none", onset_s=0.0)]
    run = np.array([0, 0, 0, 1, 1, 2])
    start = np.array([0, 40, 100, 50, 101, 10])
    label = np.array([1, 1, 1, 2, 2, 0])
    got = observable_windows(qd, specs, run, start, window=150, label=label,
                             fault_ticks=50, dt=DT)
    # window [0,150): faulty ticks 100..149 all at rest -> 0 sliding -> not observable
    # window [40,190): faulty 100..189, sliding 160..189 = 30 < 50 -> not observable
    # window [100,250): sliding 160..249 = 90 >= 50 -> observable
    # sensor [50,200) holds the onset; [101,251) does not; normal always
    assert got.tolist() == [False, False, True, True, False, True]
    # the faulty joint is what counts: another joint resting changes nothing
    qd2 = np.full((3, 400, 3), 0.3)
    qd2[0, :, 0] = 0.0
    assert observable_windows(qd2, specs, run, start, 150, label, 50, DT)[:3].all()


def test_coverage_recall_by_joint_and_observable_scores():
    label = np.array([0, 1, 1, 1, 2, 3, 3])
    obs = np.array([True, True, False, True, True, False, False])
    cov = coverage(label, obs, idx=np.array([1, 2, 4]))
    assert cov["coverage"] == pytest.approx(3 / 6)
    assert cov["per_class"] == {"actuator": pytest.approx(2 / 3), "sensor": 1.0,
                                "actuator-sensor": 0.0}
    assert cov["test"] == pytest.approx(2 / 3)
    pred = np.array([0, 1, 0, 1, 2, 0, 3])
    joint = np.array([0, 1, 1, 2, 1, 2, 2])
    r = recall_by_joint(label, pred, joint)
    assert r["actuator"] == [0.5, 1.0]
    assert np.isnan(r["sensor"][1]) and r["sensor"][0] == 1.0
    assert r["actuator-sensor"][1] == 0.5
    s = observable_scores(label, pred, obs)
    # the one missed actuator window is the unobservable one: 2/3 on all, 1 on observable
    assert s["accuracy_observable"]["actuator"] == 1.0
    assert np.isnan(s["accuracy_observable"]["actuator-sensor"])
    assert np.asarray(s["confusion_observable"]).sum() == obs.sum()
    assert observable_scores(label, pred, None) == {}


def test_window_blocks_match_a_direct_computation():
    rng = np.random.default_rng(0)
    n, W = 2, 20
    ch = rng.normal(size=(2, 120, 2 * n))
    rest = rng.random((2, 120, n)) < 0.3
    run, start = np.array([0, 1, 1]), np.array([20, 20, 95])
    mom = rng.random((3, 2 * n))
    blocks = parse_feature_set("f", "energy+rest+level+contrast+momentum")
    assert blocks == ("energy", "level", "contrast", "rest", "momentum")
    got = window_blocks(blocks, ch, rest, run, start, W, mom)
    rows = []
    for r, s in zip(run, start):
        w = ch[r, s:s + W]
        rows.append(np.concatenate([(w ** 2).sum(0), w[:, n:].mean(0) ** 2,
                                    (ch[r, s - W:s] ** 2).sum(0),
                                    (rest[r, s:s + W].sum(0) + 1) / W]))
    want = np.concatenate([np.asarray(rows), mom], axis=1)
    np.testing.assert_allclose(got, want.astype(np.float32), rtol=2e-6, atol=1e-6)
    widths = [2 * n] + [len(block_names(b, n)) for b in blocks[1:]]
    assert got.shape[1] == sum(widths) and got.dtype == np.float32
    with pytest.raises(ConfigError, match="warmup_s"):
        window_blocks(("energy", "contrast"), ch, None, np.array([0]), np.array([5]), W)


def test_rest_flags_from_the_measured_position():
    t = np.arange(1000) * DT
    rng = np.random.default_rng(1)
    # joint 1 at rest, joint 2 at 0.05 rad/s, both with 0.001 deg encoder noise
    y = np.stack([np.zeros_like(t), 0.05 * t], axis=-1)[None]
    y = y + rng.normal(0.0, np.deg2rad(0.001), y.shape)
    flags = rest_flags(y, DT, 0.02)
    assert flags.shape == y.shape and flags.dtype == bool
    assert flags[0, :, 0].all() and not flags[0, :, 1].any()
    assert not rest_flags(y, DT, 0.02 / 100)[0, :, 0].all()  # the noise is seen below it


@pytest.mark.parametrize("value, match", [
    (["level"], "energy"), (["energy+level+level"], "distinct"), (["energy+speed"], "from"),
    (["energy", "energy"], "once"), ([], "non-empty")])
def test_bad_feature_sets_are_refused(value, match):
    with pytest.raises(ConfigError, match=match):
        DiagnosisSettings(feature_sets=value)


def test_bad_oracle_and_rest_speed_are_refused():
    with pytest.raises(ConfigError, match="oracle"):
        DiagnosisSettings(oracle=["XSO"])
    with pytest.raises(ConfigError, match="rest_speed_rad_s"):
        DiagnosisSettings(rest_speed_rad_s=0.0)
    assert DiagnosisSettings(oracle="ANHVSO").oracle == ("ANHVSO",)


def test_tiny_diagnose_scores_feature_sets_oracle_and_observable_windows(tiny_config,
                                                                          tmp_path):
    from robofdc.cli import main
    from robofdc.io import read_table
    cfg = tmp_path / "fs.toml"
    cfg.write_text(TINY.replace('baselines = ["cart", "knn"]', "baselines = []")
                   + 'figures = false\nfeature_sets = ["energy", "energy+level+rest"]\n'
                   + 'oracle = ["ANHVSO"]\n')
    out = tmp_path / "fs"
    assert main(["diagnose", "--config", str(cfg), "--samples", "2000", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    base = ["VSO", "HVSO", "NHVSO", "ANHVSO"]
    assert list(m["observers"]) == (base + [f"{n}+level+rest" for n in base]
                                    + ["ANHVSO@plant", "ANHVSO@plant+level+rest"])
    cols, _ = read_table(out / "dataset.parquet")
    obs = np.asarray(cols["observable"])
    label = np.asarray(cols["label"])
    assert obs[label == 0].all()
    assert m["observable"]["coverage"] == pytest.approx(obs[label > 0].mean())
    for o in m["observers"].values():
        conf = np.asarray(o["confusion_observable"])
        assert conf.sum() <= m["dataset"]["test_samples"]
        assert set(o["recall_by_joint"]) == {"actuator", "sensor", "actuator-sensor"}
    assert "ANHVSO+level+rest.L_tau1" in cols and "ANHVSO+level+rest.R6" in cols
    assert "ANHVSO@plant.E_tau6" in cols
    table = (out / "table3.txt").read_text()
    assert "On observable windows" in table and "ANHVSO@plant ours" in table
    assert "classical on observable windows" in table
    # the detectability sweep of the trained SVMs (the paper's four observers)
    sweep = m["detectability"]
    assert set(sweep["observers"]) == set(base) and "Detectability" in table
    assert np.asarray(sweep["observers"]["ANHVSO"]["actuator"]).shape == (6, 7)
