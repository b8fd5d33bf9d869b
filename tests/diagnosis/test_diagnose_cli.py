"""``robofdc diagnose`` end to end (tiny, with a stand-in observer) and its bad inputs."""

import json

import numpy as np
import pytest
from scipy.signal import lfilter

from robofdc.cli import main
from robofdc.sim.interfaces import ObserverOutput

TINY = """
[simulation]
duration_s = 0.6
[model]
source = "scaled"  # identification needs more than two 0.6 s runs
[diagnosis]
window_s = 0.02
hop_s = 0.002
warmup_s = 0.1
onset_min_s = 0.2
onset_max_s = 0.3
min_fault_s = 0.01
nn_train_runs = 2
min_runs_per_class = 3
baselines = ["cart", "knn"]
baseline_train_samples = 1000
"""


class StandInObserver:
    """Model-free stand-in: constant-velocity position predictor, high-passed torque."""

    name = "stand-in"

    def __init__(self, alpha):
        self.alpha = alpha

    def run(self, y, tau, dt):
        pred = y.copy()
        pred[:, 2:] = 2 * y[:, 1:-1] - y[:, :-2]
        low = lfilter([self.alpha], [1, self.alpha - 1], tau, axis=1)
        z = np.zeros_like(y)
        return ObserverOutput(y, z, z, y - pred, tau - low, z)


def stand_in_factory(nominal, y, tau, dt, gains=None, *, max_samples=None):
    assert y.shape == tau.shape and y.shape[0] == 2  # nn_train_runs fault-free runs
    return {name: StandInObserver(a) for name, a in
            (("VSO", 0.5), ("HVSO", 0.2), ("NHVSO", 0.1), ("ANHVSO", 0.05))}


@pytest.fixture
def tiny_config(tmp_path, monkeypatch):
    import robofdc.diagnosis.dataset as dataset
    monkeypatch.setattr(dataset, "default_observers", stand_in_factory)
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def _check_confound(m, dataset):
    """The time-only confound of ``metrics.json``, against what the written data set
    gives a CART on the start time alone (scikit-learn), and against the design.

    In this design the three fault classes share one onset distribution (uniform in
    [onset_min_s, onset_max_s]), so their start times are the same in distribution:
    a classifier of the start time alone predicts one class per time interval, and the
    three fault classes' recalls add up to at most one (up to sampling); with the
    normal class's at most one, the average is at most 2 / 4 = 0.5. What it gains over
    chance (0.25) is the normal windows outside the onset span."""
    from sklearn.metrics import balanced_accuracy_score
    from sklearn.tree import DecisionTreeClassifier

    from robofdc.config import load_scenario
    from robofdc.diagnosis import config_schema, design_runs, split_indices
    from robofdc.io import read_table
    cols, _ = read_table(dataset)
    t, label, run = (np.asarray(cols[k]) for k in ("t_start_s", "label", "run"))
    # the split by run needs every run's class, also of the runs without a kept
    # window (not in the data set): from the design of the written configuration
    sc, sections = load_scenario(dataset.parent / "config.toml", {}, config_schema())
    design = design_runs(sc, sections["diagnosis"], m["samples"], m["seed"])
    assert np.array_equal(design.run, run) and np.array_equal(design.label, label)
    train, test = split_indices(label, run, design.run_class, "run", 0.25, m["seed"])
    assert test.size == m["dataset"]["test_samples"]
    conf = m["confound"]
    tree = DecisionTreeClassifier(min_samples_leaf=conf["time_only_min_leaf"], random_state=0)
    tree.fit(t[train, None], label[train])
    alone = balanced_accuracy_score(label[test], tree.predict(t[test, None]))
    assert conf["time_only_accuracy"] == pytest.approx(alone, abs=1e-12)
    # the design's bound, with a margin of 0.05 for the 500 test samples
    assert 0.25 < conf["time_only_accuracy"] <= 0.5 + 0.05
    # the fault classes' start times are one distribution (Kolmogorov-Smirnov, pairwise)
    from scipy.stats import ks_2samp
    for a, b in ((1, 2), (1, 3), (2, 3)):
        assert ks_2samp(t[label == a], t[label == b]).pvalue > 1e-3


def test_tiny_diagnose_writes_metrics_and_figures(tiny_config, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["diagnose", "--config", str(tiny_config), "--samples", "2000", "--seed", "1",
               "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "Table 3" in printed and "ANHVSO paper" in printed and "98.7" in printed
    m = json.loads((out / "metrics.json").read_text())
    assert m["samples"] == 2000 and m["split"] == "run" and m["kernel"] == "linear"
    assert m["dataset"]["runs_in_both"] == 0
    assert m["dataset"]["train_samples"] + m["dataset"]["test_samples"] == 2000
    for name in ("VSO", "HVSO", "NHVSO", "ANHVSO"):
        o = m["observers"][name]
        acc = o["accuracy"]
        for key in ("normal", "actuator", "sensor", "actuator-sensor", "average"):
            assert 0.0 <= acc[key] <= 1.0
        cm = np.asarray(o["confusion"])
        assert cm.shape == (4, 4) and cm.sum() == m["dataset"]["test_samples"]
        assert set(o["baselines"]) == {"cart", "knn"}
        assert o["baselines"]["knn"]["train_samples"] == 1000
        assert (out / f"residuals_{name}.png").stat().st_size > 10_000
        q = o["quality"]  # per joint, unit in the key
        assert set(q) == {"fault_free_torque_rms_Nm", "fault_free_torque_rms_sliding_Nm",
                          "fault_free_position_rms_rad",
                          "actuator_estimate_error_rms_Nm", "actuator_detection_delay_s",
                          "sensor_onset_peak_over_noise"}
        assert all(len(v) == 6 for v in q.values())
    assert m["dataset"]["quality_runs"]["runs"] == 16
    cl = m["classical"]  # shaped like an observer's
    assert set(cl["accuracy"]) == set(m["observers"]["VSO"]["accuracy"])
    assert np.asarray(cl["confusion"]).sum() == m["dataset"]["test_samples"]
    _check_confound(m, out / "dataset.parquet")
    assert "classical" in printed and "confound" in printed
    for f in ("energies.png", "confusion.png", "quality.png", "table3.txt", "config.toml",
              "dataset.parquet"):
        assert (out / f).stat().st_size > 0
    from robofdc.io import read_table
    cols, meta = read_table(out / "dataset.parquet")
    assert cols["label"].size == 2000 and "ANHVSO.E_tau6" in cols
    assert cols["classical.torque6"].dtype == np.float32 and "classical.step1" in cols
    assert "[diagnosis]" in meta["robofdc.config"] and "[noise]" in meta["robofdc.config"]
    # varied motion by default: each run's reference in the rows, the family in metrics
    assert cols["ref_phase_deg1"].dtype == np.float32
    per_run = {r: p for r, p in zip(cols["run"], cols["ref_phase_deg1"])}
    assert len(set(per_run.values())) == len(per_run) > 100
    assert np.all((cols["ref_amplitude_scale2"] >= 0.75) & (cols["ref_amplitude_scale2"] <= 1.25))
    motion = m["dataset"]["motion"]
    assert motion["motion"] == "varied" and motion["amplitude_scale"] == [0.75, 1.25]
    assert motion["frequency_scale"] == [0.75, 1.25] and motion["random_phase"] is True
    assert 0.75 <= motion["drawn_frequency_scale"][0] < motion["drawn_frequency_scale"][1] <= 1.25
    assert json.loads(meta["robofdc.dataset"])["motion"] == "varied"
    assert not list(out.glob(".*tmp*"))  # no temporary left


def test_random_split_option(tiny_config, tmp_path):
    out = tmp_path / "r"
    cfg = tmp_path / "nofig.toml"
    cfg.write_text(TINY + "figures = false\nsave_dataset = false\nbaselines = []\n")
    cfg.write_text(cfg.read_text().replace('baselines = ["cart", "knn"]\n', ""))
    assert main(["diagnose", "--config", str(cfg), "--samples", "800", "--split",
                 "random", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["config.toml", "metrics.json",
                                                     "table3.txt"]
    m = json.loads((out / "metrics.json").read_text())
    # test_fraction 0.25 of each class's 200 samples
    assert m["dataset"]["test_per_class"] == {"normal": 50, "actuator": 50, "sensor": 50,
                                              "actuator-sensor": 50}


@pytest.mark.parametrize("args,extra,match", [
    (["--kernel", "poly"], "", "--kernel"),
    (["--split", "half"], "", "--split"),
    (["--samples", "2001"], "", "multiple of 4"),
    (["--samples", "-8"], "", "--samples"),
    ([], "[simulation]\nduration_s = 1.0\n[diagnosis]\nwindow_s = 5.0\n", "window_s"),
    ([], "[noise]\nposition_deg = nan\n", "noise.position_deg"),
    ([], "[noise]\ntorque_Nm = -0.01\n", "noise.torque_Nm"),
    ([], "[diagnosis]\nbogus = 1\n", "diagnosis.bogus"),
    ([], "[diagnosis]\nlabels = \"straddle\"\n", "labels"),
    ([], "[diagnosis]\nmin_fault_s = -0.1\n", "min_fault_s"),
    ([], "[diagnosis]\nmotion = \"random\"\n", "diagnosis.motion"),
    # joint 3 moves around -180 deg by 20 deg; its limit is -225 deg: a factor 3 leaves it
    ([], "[trajectory]\namplitude_scale = [0.75, 3.0]\n",
     "trajectory.amplitude_scale: expected offset_deg +- amplitude_deg * max scale inside "
     "[-225, 45] deg on joint 3, got '[0.75, 3.0]: -180 +- 20 * 3 deg'"),
    ([], "[trajectory]\namplitude_scale = [-0.25, 1.25]\n",
     "trajectory.amplitude_scale: expected [min, max] with 0 <= min <= max, got [-0.25, 1.25]"),
    ([], "[trajectory]\nfrequency_scale = [1.25, 0.75]\n",
     "trajectory.frequency_scale: expected [min, max] with 0 <= min <= max, got [1.25, 0.75]"),
    ([], "[trajectory]\nfrequency_scale = [0.75, nan]\n", "trajectory.frequency_scale"),
    # Gaussian-kernel parameters
    ([], "[diagnosis]\nrbf_gamma = -0.5\n", "diagnosis.rbf_gamma"),
    ([], "[diagnosis]\nrbf_components = 0\n", "diagnosis.rbf_components"),
    ([], "[diagnosis]\nrbf_components = 2.5\n", "diagnosis.rbf_components"),
    ([], "[diagnosis]\nkernels = [\"poly\"]\n", "diagnosis.kernels"),
    ([], "[diagnosis]\nkernels = []\n", "diagnosis.kernels"),
    ([], "[diagnosis]\nkernels = [\"rbf\", \"rbf\"]\n", "diagnosis.kernels"),
    ([], "[diagnosis]\nkernels = [\"rbf\"]\nloss = \"hinge\"\n", "loss"),
    (["--kernel", "rbf"], "[diagnosis]\nloss = \"hinge\"\n", "loss"),
    (["--kernel", "linear,poly"], "", "--kernel"),
    (["--kernel", "rbf,rbf"], "", "--kernel"),
])
def test_bad_inputs_one_line_exit_2_nothing_written(tmp_path, capsys, args, extra, match):
    out = tmp_path / "never"
    argv = ["diagnose", "--out", str(out)] + args
    if extra:
        cfg = tmp_path / "bad.toml"
        cfg.write_text(extra)
        argv += ["--config", str(cfg)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robofdc: error:") and match in err and "\n" not in err
    assert not out.exists()


def test_linear_and_gaussian_kernels_side_by_side(tiny_config, tmp_path):
    """``--kernel linear,rbf``: both SVMs per observer; the first stays the headline."""
    out = tmp_path / "k"
    cfg = tmp_path / "k.toml"
    cfg.write_text(TINY.replace('baselines = ["cart", "knn"]', "baselines = []")
                   + "figures = false\nsave_dataset = false\nrbf_components = 50\n")
    assert main(["diagnose", "--config", str(cfg), "--samples", "800", "--kernel",
                 "linear,rbf", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["kernel"] == "linear" and m["kernels"] == ["linear", "rbf"]
    assert m["config"]["diagnosis"]["kernels"] == ["linear", "rbf"]
    assert 'kernels = ["linear", "rbf"]' in (out / "config.toml").read_text()
    for o in m["observers"].values():
        assert set(o["kernels"]) == {"linear", "rbf"}
        assert o["accuracy"] == o["kernels"]["linear"]["accuracy"]
        for k in o["kernels"].values():
            assert np.asarray(k["confusion"]).sum() == m["dataset"]["test_samples"]
            assert k["svm_fit_s"] > 0 and k["svm_fit_cpu_s"] > 0 and k["svm_converged"]
    table = (out / "table3.txt").read_text().splitlines()
    assert "kernel" in table[1]
    rows = [line.split() for line in table[2:table.index("")]]  # the classical row follows
    assert [r[:2] for r in rows[:2]] == [["normal", "linear"], ["normal", "rbf"]]
    anhvso = m["observers"]["ANHVSO"]["kernels"]["rbf"]["accuracy"]["average"]
    assert rows[-1][:2] == ["average", "rbf"] and rows[-1][-1] == f"{100 * anhvso:.1f}"
    assert rows[-1][-2] == "98.7"  # the paper's ANHVSO beside each row


def test_failure_mid_run_leaves_nothing(tiny_config, tmp_path, monkeypatch):
    import robofdc.experiments.diagnose as diag

    def broken(*a, **k):
        raise RuntimeError("table failed")
    # Fails inside the output block, after dataset.parquet and config.toml were written
    # to their temporary names: everything must be rolled back.
    monkeypatch.setattr(diag, "format_table3", broken)
    cfg = tmp_path / "nofig.toml"
    cfg.write_text(TINY + "figures = false\n")
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        main(["diagnose", "--config", str(cfg), "--samples", "400", "--out", str(out)])
    assert not out.exists()


@pytest.mark.parametrize(("robot", "n"), [("ur5", 6), ("panda", 7)])
def test_tiny_diagnose_of_another_robot(tiny_config, tmp_path, capsys, robot, n):
    out = tmp_path / "out"
    rc = main(["diagnose", "--robot", robot, "--config", str(tiny_config), "--samples", "800",
               "--seed", "2", "--out", str(out)])
    assert rc == 0
    assert "Table 3" in capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    assert m["robot"] == robot and len(m["features"]) == 2 * n
    assert m["features"][n] == "E_tau1"
    assert m["dataset"]["motion"]["base"]["offset_deg"].__len__() == n
    assert f'name = "{robot}"' in (out / "config.toml").read_text()
    for name in ("VSO", "ANHVSO"):
        assert np.asarray(m["observers"][name]["confusion"]).shape == (4, 4)


def test_momentum_features_add_their_own_columns(tiny_config, tmp_path):
    """``momentum_features = true``: each observer scored again on its energies plus the
    classical statistics, ``<OBSERVER>+momentum`` beside it."""
    from robofdc.diagnosis import with_momentum_features
    from robofdc.io import read_table
    out = tmp_path / "mf"
    cfg = tmp_path / "mf.toml"
    cfg.write_text(TINY.replace('baselines = ["cart", "knn"]', "baselines = []")
                   + "figures = false\nmomentum_features = true\n")
    assert main(["diagnose", "--config", str(cfg), "--samples", "800", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    base = ["VSO", "HVSO", "NHVSO", "ANHVSO"]
    assert list(m["observers"]) == base + [f"{n}+momentum" for n in base]
    table = (out / "table3.txt").read_text()
    assert "ANHVSO+momentum ours" in table.splitlines()[1]
    cols, _ = read_table(out / "dataset.parquet")
    assert not any("+momentum" in c for c in cols)  # the data set holds no copies
    # content: energies first, then T_1..n, then S_1..n
    feats = {"A": np.arange(8, dtype=np.float32).reshape(2, 4)}
    cl = {"torque": np.array([[10, 11], [12, 13]]), "step": np.array([[20, 21], [22, 23]])}
    got = with_momentum_features(feats, cl)
    assert set(got) == {"A", "A+momentum"}
    np.testing.assert_array_equal(got["A+momentum"],
                                  [[0, 1, 2, 3, 10, 11, 20, 21], [4, 5, 6, 7, 12, 13, 22, 23]])
