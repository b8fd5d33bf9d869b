"""Campaign execution on Dask: 2-worker cluster, SIGKILL + resume, refusal, clean-up.

One small campaign (8 points x 1 run of 0.6 s at 1 kHz, network off, classifier on)
is run once, uninterrupted, on a 2-worker LocalCluster the test starts and passes
as an existing scheduler; the other tests compare against its shards and metrics,
and it is compared with the same campaign run in the test's process, without Dask.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from robofdc.campaign import load_campaign, run_campaign
from robofdc.campaign.results import METRICS_FILE, write_results
from robofdc.campaign.tasks import SHARDS, prepare_setup, run_point, shard_path
from robofdc.cli import main

CONFIG = """
[simulation]
duration_s = 0.6

[fault]
kind = "actuator"
joint = 2
onset_s = 0.4

[diagnosis]
window_s = 0.05
hop_s = 0.01
warmup_s = 0.2
onset_min_s = 0.3
onset_max_s = 0.5

[campaign]
design = "grid"
runs_per_point = 1
seed = 3
calibration_runs = 2
settle_s = 0.05
classifier_samples = 400
nn = "none"

[sweep]
noise_position_deg = [0.001, 0.003]
fault_kind = ["none", "actuator", "sensor", "actuator-sensor"]
"""


def _tables(out: Path, n: int):
    return [pq.read_table(shard_path(out, i)) for i in range(n)]


def _same(a, b) -> bool:
    """Tables equal value by value, NaN equal to NaN (pyarrow's equals says NaN != NaN)."""
    def norm(v):
        if isinstance(v, float) and math.isnan(v):
            return "NaN"
        if isinstance(v, list):
            return [norm(x) for x in v]
        if isinstance(v, dict):
            return {k: norm(x) for k, x in v.items()}
        return v
    return (a.schema == b.schema and a.schema.metadata == b.schema.metadata
            and norm(a.to_pylist()) == norm(b.to_pylist()))


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "campaign.toml"
    path.write_text(CONFIG)
    return path


@pytest.fixture(scope="module")
def reference(config, tmp_path_factory):
    """The uninterrupted campaign, on a LocalCluster of 2 single-thread workers."""
    from dask.distributed import LocalCluster
    out = tmp_path_factory.mktemp("reference")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        summary = run_campaign(load_campaign(config), out, scheduler=cluster.scheduler_address)
        # an existing cluster is left as it was
        assert len(cluster.workers) == 2 and cluster.status.name == "running"
    return out, summary


def test_two_worker_cluster_runs_the_campaign(reference, config, tmp_path):
    out, s = reference
    assert s["computed"] == 8 and s["reused"] == 0 and not s["crashed"]
    assert s["nonfinite_runs"] == 0
    metrics = json.loads((out / "campaign_metrics.json").read_text())
    assert metrics["points"] == 8 and metrics["runs"] == 8
    assert set(metrics["observers"]) == {"VSO", "HVSO", "NHVSO", "ANHVSO"}
    assert set(metrics["by_parameter"]) == {"noise_position_deg", "fault_kind"}
    acc = metrics["overall"]["ANHVSO"]["accuracy"]
    assert set(acc) == {"normal", "actuator", "sensor", "actuator-sensor", "average"}
    for name in ("roc.png", "vs_noise_position_deg.png", "vs_fault_kind.png"):
        assert (out / name).stat().st_size > 10_000
    t = pq.read_table(shard_path(out, 3))
    assert t.num_rows == 4 and set(t.column("observer").to_pylist()) == {
        "VSO", "HVSO", "NHVSO", "ANHVSO"}
    meta = json.loads(t.schema.metadata[b"robofdc.point"])
    assert meta["index"] == 3 and meta["values"]["fault_kind"] == "actuator-sensor"
    assert not [p for p in out.rglob(".*")]
    # The same campaign in this process, without Dask (setup, the 8 points one after
    # the other, aggregation): every shard and every metric equal to the cluster's.
    campaign = load_campaign(config)
    local = tmp_path / "in_process"
    (local / SHARDS).mkdir(parents=True)
    prepare_setup(campaign, local)
    for i in range(len(campaign.points)):
        run_point(campaign, str(local), i)
    write_results(campaign, local, figures=False)
    for a, b in zip(_tables(local, 8), _tables(out, 8)):
        assert _same(a, b)
    assert json.loads((local / METRICS_FILE).read_text()) == metrics
    # and the values are what they claim to be: fractions, each average the mean of
    # the classes present (a fault-free point has only "normal"), 6 of 8 runs faulty
    for name, m in metrics["overall"].items():
        assert m["runs"] == 8 and m["fault_runs"] == 6, name
        a = m["accuracy"]
        classes = [a[c] for c in ("normal", "actuator", "sensor", "actuator-sensor")]
        assert all(0.0 <= v <= 1.0 for v in classes), (name, a)
        assert a["average"] == pytest.approx(sum(classes) / 4, abs=1e-12), (name, a)
        for key in ("detection_rate", "false_alarm_fraction", "isolation_accuracy", "auc"):
            assert 0.0 <= m[key] <= 1.0, (name, key, m[key])
        assert m["false_alarms_per_s"] >= 0.0
        by_kind = metrics["by_parameter"]["fault_kind"]
        assert sorted(by_kind["levels"]) == sorted(("none", "actuator", "sensor",
                                                   "actuator-sensor"))
        for kind, p in zip(by_kind["levels"], by_kind[name]):
            present = {c for c, v in p["accuracy"].items() if v is not None} - {"average"}
            assert present == ({"normal"} if kind == "none" else {"normal", kind}), (name, kind)
            assert p["accuracy"]["average"] == pytest.approx(
                sum(p["accuracy"][c] for c in present) / len(present), abs=1e-12)
            assert p["fault_runs"] == (0 if kind == "none" else 2) and p["runs"] == 2


def test_sigkill_half_way_then_rerun_gives_identical_results(config, reference, tmp_path):
    ref_out, _ = reference
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "robofdc", "campaign", str(config), "--out", str(out),
           "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / "shards").glob("point-*.parquet"))) >= 3:
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the client and its worker processes
        proc.wait()
    done = sorted(p.name for p in (out / "shards").glob("point-*.parquet"))
    assert 3 <= len(done) < 8, f"kill came too late or too early: {done}"
    for name in done:  # every final name is a complete shard
        pq.read_table(out / "shards" / name)
    # a fresh, partial temporary file as a killed writer leaves it
    (out / "shards" / ".point-000007.parquet.abc123.tmp").write_bytes(b"PAR1 partial")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"{8 - len(done)} computed, {len(done)} reused" in res.stdout
    names = sorted(p.name for p in (out / "shards").iterdir())
    assert names == [f"point-{i:06d}.parquet" for i in range(8)]  # no temporaries, no duplicates
    for a, b in zip(_tables(out, 8), _tables(ref_out, 8)):
        assert _same(a, b)
    assert json.loads((out / "campaign_metrics.json").read_text()) == \
        json.loads((ref_out / "campaign_metrics.json").read_text())


def test_corrupt_shard_is_recomputed_and_other_config_refused(config, reference, tmp_path,
                                                               capsys):
    import shutil
    ref_out, _ = reference
    out = tmp_path / "copy"
    shutil.copytree(ref_out, out)
    shard_path(out, 5).write_bytes(b"not parquet")        # e.g. a foreign or damaged file
    s = run_campaign(load_campaign(config), out, workers=1)
    assert s["computed"] == 1 and s["reused"] == 7 and s["bad_shards_removed"] == 1
    assert _same(pq.read_table(shard_path(out, 5)), pq.read_table(shard_path(ref_out, 5)))

    other = tmp_path / "other.toml"
    other.write_text(CONFIG.replace("seed = 3", "seed = 4"))
    before = sorted(p.name for p in out.rglob("*"))
    assert main(["campaign", str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "holds another campaign" in err[0]
    assert sorted(p.name for p in out.rglob("*")) == before
