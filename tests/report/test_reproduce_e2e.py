"""``robofdc reproduce`` end to end at the smoke scale (seconds of simulated time).

Slow (numba compilation and several closed-loop batches): marked ``slow``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def _deterministic(metrics: dict) -> dict:
    m = dict(metrics)
    m.pop("run_info", None)
    m.pop("report_path", None)
    for st in m.get("stages", {}).values():
        st.pop("traceback", None)
    return m


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same seed twice, into two directories."""
    from robofdc.experiments.reproduce import reproduce
    base = tmp_path_factory.mktemp("reproduce")
    a = reproduce(base / "a", scale="smoke", seed=3, progress=False)
    b = reproduce(base / "b", scale="smoke", seed=3, progress=False)
    return base, a, b


def test_outputs_complete(two_runs):
    from robofdc.experiments.reproduce import FIGURE_FILES
    base, a, _ = two_runs
    out = base / "a"
    assert a["report_path"] == str(out / "report.html")
    for name in ("report.html", "metrics.json", "config.toml", "dataset.parquet"):
        assert (out / name).is_file(), name
    for name in FIGURE_FILES.values():
        assert (out / "figures" / name).stat().st_size > 1000, name
    assert all(s["status"] == "ok" for s in a["stages"].values()), a["stages"]
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["run_info"]["peak_rss_mib"] > 0
    assert set(doc["run_info"]["stage_wall_s"]) >= {"simulate", "diagnosis", "control",
                                                   "detection", "report"}
    # nothing but the two reports in the parent: no temporary left
    assert sorted(p.name for p in base.iterdir()) == ["a", "b"]


def test_same_seed_same_metrics(two_runs):
    base, _, _ = two_runs
    a = json.loads((base / "a" / "metrics.json").read_text())
    b = json.loads((base / "b" / "metrics.json").read_text())
    assert _deterministic(a) == _deterministic(b)


def test_config_round_trip(two_runs):
    """config.toml is a complete configuration: feeding it back changes nothing."""
    from robofdc.experiments.reproduce import load_config, scale_plan
    base, a, _ = two_runs
    s1, sec1 = load_config(base / "a" / "config.toml", scale_plan("smoke"), seed=3)
    assert a["config_toml"] == (base / "a" / "config.toml").read_text()
    from robofdc.config import to_toml
    assert to_toml(sec1) == a["config_toml"]


def _wait_for(pred, timeout: float) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.2)
    return False


def test_sigint_leaves_no_half_written_report(tmp_path):
    """Ctrl-C mid-run: the previous report stays whole, no temporary is left behind."""
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.html").write_text("previous report")
    stale = tmp_path / ".rep.partial-stale"   # what a killed (SIGKILL) run leaves
    stale.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "robofdc", "reproduce", "--scale", "smoke",
                             "--out", str(out), "--no-progress"], stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env)
    try:
        # the run has started once it removed the stale temporary and made its own
        started = _wait_for(lambda: not stale.exists() and any(
            p.name.startswith(".rep.partial-") for p in tmp_path.iterdir()), 300)
        assert started, "reproduce did not start"
        # let it get into a stage (some output written into the temporary)
        _wait_for(lambda: any((p / "figures").is_dir() and any((p / "figures").iterdir())
                              for p in tmp_path.glob(".rep.partial-*")), 120)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    assert [p.name for p in out.iterdir()] == ["report.html"]
    assert (out / "report.html").read_text() == "previous report"
