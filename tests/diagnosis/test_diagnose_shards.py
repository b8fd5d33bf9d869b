"""``robofdc diagnose --scheduler``: the data set on a 2-worker Dask LocalCluster, in
Parquet shards, the same as in-process; a rerun computes only the missing shards."""

import json

import numpy as np
import pytest

from robofdc.cli import main
from robofdc.errors import ConfigError
from robofdc.io import read_table
from test_diagnose_cli import TINY, stand_in_factory, tiny_config  # noqa: F401 (the fixture)

# several chunks (7 runs each), every kind of column: further feature sets with the
# rest flags and the classical statistics
SHARDED = TINY.replace('baselines = ["cart", "knn"]', 'baselines = ["cart"]') + (
    "chunk_runs = 7\nfigures = false\n"
    'feature_sets = ["energy", "energy+level+rest", "energy+momentum"]\n')


@pytest.fixture
def sharded_config(tiny_config, tmp_path):  # noqa: F811 - the fixture imported above
    path = tmp_path / "sharded.toml"
    path.write_text(SHARDED)
    return path


def _untimed(obj):
    """``obj`` without the keys that measure time or the machine."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items()
                if k not in ("timings_s", "provenance") and not k.endswith(("fit_s", "cpu_s", "predict_s"))}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


def test_local_cluster_gives_the_in_process_dataset_and_metrics(sharded_config, tmp_path,
                                                                capsys):
    here, there = tmp_path / "here", tmp_path / "there"
    argv = ["diagnose", "--config", str(sharded_config), "--samples", "800", "--seed", "3"]
    assert main(argv + ["--out", str(here)]) == 0
    capsys.readouterr()
    assert main(argv + ["--out", str(there), "--scheduler", "local:2"]) == 0
    err = capsys.readouterr().err
    shards = sorted((there / "shards").glob("chunk-*.parquet"))
    assert len(shards) > 3
    assert f"{len(shards)} chunks: 0 shards present, {len(shards)} to compute" in err
    assert not (here / "shards").exists()  # in-process: no shards
    # every column of the data set equal, and its metadata (configuration, seed, units)
    a, meta_a = read_table(here / "dataset.parquet")
    b, meta_b = read_table(there / "dataset.parquet")
    assert list(a) == list(b) and meta_a == meta_b
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    ma = json.loads((here / "metrics.json").read_text())
    mb = json.loads((there / "metrics.json").read_text())
    assert _untimed(ma) == _untimed(mb)
    # the same stage times, and the cluster's own
    ta, tb = ma["timings_s"], mb["timings_s"]
    assert set(tb) == set(ta) | {"chunks_wall_s", "gather_s"}
    assert tb["gather_s"] > 0 and tb["simulate_s"] > 0
    # the shards hold the rows' features only (no time series): 800 rows in all
    rows = 0
    for path in shards:
        cols, meta = read_table(path)
        assert all(c == "observable" or c.split("/")[0] in ("features", "extra", "classical")
                   for c in cols)
        chunk = json.loads(meta["robofdc.chunk"])
        assert len(cols["observable"]) == chunk["row1"] - chunk["row0"]
        rows += chunk["row1"] - chunk["row0"]
    assert rows == 800
    assert not list((there / "shards").glob(".*"))  # no temporary left


def _same_dataset(x, y):
    for name in ("features", "extra_features", "classical"):
        dx, dy = getattr(x, name), getattr(y, name)
        assert set(dx) == set(dy)
        for k in dx:
            if k != "settings":
                assert dx[k].dtype == dy[k].dtype and np.array_equal(dx[k], dy[k]), (name, k)
    assert np.array_equal(x.observable, y.observable)
    assert np.array_equal(x.label, y.label) and np.array_equal(x.fault_joint, y.fault_joint)
    ex, ey = x.examples, y.examples
    assert ex["joint"] == ey["joint"] and ex["onset_s"] == ey["onset_s"]
    np.testing.assert_array_equal(ex["t"], ey["t"])
    for obs in x.features:
        for c, (pos, tau) in ex[obs].items():
            np.testing.assert_array_equal(pos, ey[obs][c][0])
            np.testing.assert_array_equal(tau, ey[obs][c][1])


def test_rerun_computes_only_the_missing_shard(sharded_config, tmp_path):
    from robofdc.config import load_scenario
    from robofdc.diagnosis import config_schema, generate_dataset
    scenario, sections = load_scenario(sharded_config, {}, config_schema())
    settings = sections["diagnosis"]

    def run(seed=3, **kw):
        return generate_dataset(scenario, settings, 800, seed,
                                observer_factory=stand_in_factory, **kw)

    here = run()
    out = tmp_path / "out"
    first = run(scheduler="local:2", out_dir=out)
    shards = sorted((out / "shards").glob("chunk-*.parquet"))
    stamps = {p: p.stat().st_mtime_ns for p in shards}
    victim = shards[3]
    victim.unlink()
    stale = out / "shards" / f".{victim.name}.killed.tmp.parquet"  # a killed worker's
    stale.write_bytes(b"half a shard")
    said = []
    again = run(scheduler="local:2", out_dir=out, progress=said.append)
    assert f"{len(shards)} chunks: {len(shards) - 1} shards present, 1 to compute" in said
    assert victim.exists() and not stale.exists()
    assert {p: p.stat().st_mtime_ns for p in shards if p != victim} == {
        p: t for p, t in stamps.items() if p != victim}
    # complete: nothing to compute, no cluster started
    said.clear()
    last = run(scheduler="local:2", out_dir=out, progress=said.append)
    assert f"{len(shards)} chunks: {len(shards)} shards present, 0 to compute" in said
    for d in (first, again, last):
        _same_dataset(here, d)
    # another seed into the same directory: refused before anything is computed
    with pytest.raises(ConfigError, match=r"^--out: .*another data set") as err:
        run(seed=4, scheduler="local:2", out_dir=out)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("args,match", [
    (["--scheduler", "local:0"], "--scheduler: expected local:N"),
    (["--scheduler", "local:two"], "--scheduler: expected local:N"),
    (["--scheduler", " "], "--scheduler: expected a scheduler address"),
    (["--scheduler", "local:2", "--load-model", "m.rfdc", "--input", "log.csv"],
     "--scheduler: expected no value with --load-model"),
])
def test_bad_scheduler_one_line_exit_2(tmp_path, capsys, args, match):
    out = tmp_path / "never"
    assert main(["diagnose", "--out", str(out)] + args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robofdc: error:") and match in err and "\n" not in err
    assert not out.exists()
