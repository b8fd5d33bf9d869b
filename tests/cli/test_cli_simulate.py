"""``robofdc simulate`` from the command line: outputs, labels, one-line errors."""

import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from robofdc.cli import main


def test_simulate_writes_parquet_and_figure(tmp_path):
    out, png = tmp_path / "sim.parquet", tmp_path / "fig.png"
    rc = main(["simulate", "--fault", "actuator", "--joint", "2", "--duration", "0.6",
               "--onset", "0.3", "--runs", "2", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    table = pq.read_table(out)
    assert table.num_rows == 2 * 600
    cols = table.to_pydict()
    assert set(cols["fault_name"]) == {"normal", "actuator"}
    assert max(cols["fault_joint"]) == 2
    assert b"robofdc.config" in table.schema.metadata
    assert png.stat().st_size > 10_000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_simulate_same_seed_identical(tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    for p in (a, b):
        assert main(["simulate", "--fault", "sensor", "--duration", "0.3", "--onset", "0.1",
                     "--seed", "9", "--out", str(p)]) == 0
    ta, tb = pq.read_table(a).to_pydict(), pq.read_table(b).to_pydict()
    for k in ta:
        np.testing.assert_array_equal(np.asarray(ta[k]), np.asarray(tb[k]))


@pytest.mark.parametrize("args, fragment", [
    (["--duration", "-1"], "duration_s"),
    (["--duration", "0"], "duration_s"),
    (["--rate", "0"], "rate_hz"),
    (["--fault", "leak"], "--fault"),
    (["--fault", "actuator", "--joint", "7"], "joint"),
    (["--fault", "actuator", "--joint", "0"], "joint"),
    (["--fault", "actuator", "--magnitude", "nan"], "--magnitude"),
    (["--fault", "sensor", "--magnitude", "abc"], "--magnitude"),
    (["--config", "/nonexistent/x.toml"], "--config"),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, fragment):
    out = tmp_path / "o.parquet"
    with pytest.raises(SystemExit) as info:
        rc = main(["simulate", *args, "--out", str(out)])
        raise SystemExit(rc)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, fragment", [
    ('variation = "per-run"\namplitude_scale = [0.75, 3.0]\n',
     "trajectory.amplitude_scale: expected offset_deg +- amplitude_deg * max scale inside "
     "[-225, 45] deg on joint 3, got '[0.75, 3.0]: -180 +- 20 * 3 deg'"),
    ("amplitude_scale = [-0.25, 1.25]\n",
     "trajectory.amplitude_scale: expected [min, max] with 0 <= min <= max, got [-0.25, 1.25]"),
    ("frequency_scale = [1.25, 0.75]\n",
     "trajectory.frequency_scale: expected [min, max] with 0 <= min <= max, got [1.25, 0.75]"),
    ("amplitude_scale = [nan, 1.25]\n",
     "trajectory.amplitude_scale: expected a finite number, got nan"),
    ('variation = "each"\n', "trajectory.variation"),
])
def test_bad_reference_family_one_line_exit_2_nothing_written(tmp_path, capsys, text, fragment):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[trajectory]\n" + text)
    out = tmp_path / "o.parquet"
    assert main(["simulate", "--config", str(cfg), "--duration", "0.2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def _ref_params(table, n_steps):
    cols = table.to_pydict()
    return {k: np.asarray(v)[::n_steps] for k, v in cols.items() if k.startswith("ref_")}


def test_per_run_references_written_with_the_runs(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[trajectory]\nvariation = "per-run"\n')
    a, b, fixed = tmp_path / "a.parquet", tmp_path / "b.parquet", tmp_path / "f.parquet"
    for p in (a, b):
        assert main(["simulate", "--config", str(cfg), "--duration", "0.2", "--runs", "3",
                     "--seed", "4", "--out", str(p)]) == 0
    assert main(["simulate", "--duration", "0.2", "--runs", "3", "--seed", "4",
                 "--out", str(fixed)]) == 0
    ta, tb, tf = (pq.read_table(p) for p in (a, b, fixed))
    pa_, pf = _ref_params(ta, 200), _ref_params(tf, 200)
    assert len(pa_) == 18 and ta.schema.field("ref_phase_deg1").type == "float"
    assert len(set(pa_["ref_phase_deg1"])) == 3                   # one reference per run
    assert all(np.all(pf[k] == 1.0) for k in pf if "scale" in k)  # fixed: the base itself
    assert all(np.all(pf[k] == 0.0) for k in pf if "phase" in k)
    for k, v in ta.to_pydict().items():                           # same seed, same runs
        np.testing.assert_array_equal(np.asarray(v), np.asarray(tb.column(k).to_pylist()))
    # each run follows the reference its parameters describe
    from robofdc.trajectory import SinusoidTrajectory
    refs = SinusoidTrajectory(variation="per-run").draw(4, 3)
    q_ref = np.asarray(ta.column("q_ref3").to_pylist()).reshape(3, 200)
    np.testing.assert_array_equal(q_ref, refs.evaluate(np.arange(200) * 1e-3).q[:, :, 2])
    np.testing.assert_array_equal(pa_["ref_frequency_scale2"],
                                  refs.frequency_scale[:, 1].astype(np.float32))


def test_unknown_config_key_from_subprocess(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[fault]\nbogus = 1\n")
    out = tmp_path / "o.parquet"
    proc = subprocess.run([sys.executable, "-m", "robofdc", "simulate", "--config", str(cfg),
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "fault.bogus" in proc.stderr
    assert not out.exists()
