"""Per-run references in a campaign ([trajectory] variation): every stage follows it,
and each shard records each run's reference."""

import numpy as np
import pyarrow.parquet as pq

from robofdc.campaign import load_campaign
from robofdc.campaign.design import point_scenario
from robofdc.campaign.tasks import (SHARDS, _classifier_settings, prepare_setup, run_point,
                                    shard_path)

CONFIG = """
[simulation]
duration_s = 0.6

[trajectory]
variation = "{variation}"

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
runs_per_point = 2
calibration_runs = 2
settle_s = 0.05
classifier = false
nn = "none"

[sweep]
fault_kind = ["none", "sensor"]
"""


def _campaign(tmp_path, variation):
    path = tmp_path / f"{variation}.toml"
    path.write_text(CONFIG.format(variation=variation))
    return load_campaign(path)


def test_per_run_references_in_every_shard(tmp_path):
    campaign = _campaign(tmp_path, "per-run")
    assert _classifier_settings(campaign).motion == "varied"
    out = tmp_path / "out"
    (out / SHARDS).mkdir(parents=True)
    prepare_setup(campaign, out)
    phases = []
    for i, point in enumerate(campaign.points):
        run_point(campaign, str(out), i)
        t = pq.read_table(shard_path(out, i))
        assert t.num_rows == 2 * 4                              # (run, observer)
        refs = point_scenario(campaign, point).trajectory.draw(point.seed, 2)
        run = np.asarray(t.column("run").to_pylist())
        for k in (1, 4, 6):
            np.testing.assert_allclose(t.column(f"ref_phase_deg{k}").to_pylist(),
                                       np.rad2deg(refs.phase[run, k - 1]), rtol=1e-12)
            np.testing.assert_allclose(t.column(f"ref_amplitude_scale{k}").to_pylist(),
                                       refs.amplitude_scale[run, k - 1], rtol=1e-12)
        phases.append(refs.phase)
    assert not np.array_equal(phases[0], phases[1])             # each point its own seed


def test_fixed_reference_by_default(tmp_path):
    campaign = _campaign(tmp_path, "fixed")
    assert _classifier_settings(campaign).motion == "fixed"
    out = tmp_path / "out"
    (out / SHARDS).mkdir(parents=True)
    prepare_setup(campaign, out)
    run_point(campaign, str(out), 1)
    t = pq.read_table(shard_path(out, 1))
    assert set(t.column("ref_amplitude_scale3").to_pylist()) == {1.0}
    assert set(t.column("ref_phase_deg2").to_pylist()) == {0.0}
