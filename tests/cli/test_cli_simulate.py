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


def test_unknown_config_key_from_subprocess(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[fault]\nbogus = 1\n")
    out = tmp_path / "o.parquet"
    proc = subprocess.run([sys.executable, "-m", "robofdc", "simulate", "--config", str(cfg),
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "fault.bogus" in proc.stderr
    assert not out.exists()
