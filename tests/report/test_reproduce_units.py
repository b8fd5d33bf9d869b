"""Pieces of robofdc.experiments.reproduce that need no simulation."""

import math

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.experiments import reproduce as rp


def _runs_by_the_documented_rule(settings, samples: int, windows_per_fault_run: int):
    """(fault runs per class, normal runs) by docs/diagnosis.md, "Sizes": each fault
    class gets ``max(min_runs_per_class, ceil(1.1 * samples/4 / fault windows per fault
    run))`` runs; with onset labels a normal run is simulated every fourth round, and in
    each of the first ``min_runs_per_class`` rounds."""
    per_class = max(settings.min_runs_per_class,
                    math.ceil(1.1 * (samples // 4) / windows_per_fault_run))
    m = settings.min_runs_per_class
    return per_class, sum(1 for r in range(per_class) if r < m or r % 4 == 0)


def test_scale_plans():
    from robofdc.diagnosis import PAPER_SAMPLES, DiagnosisSettings, design_runs, split_indices
    from robofdc.scenario import Scenario
    assert rp.scale_plan("paper").samples == PAPER_SAMPLES == 2_000_000
    quick = rp.scale_plan("quick")
    st = DiagnosisSettings(**quick.overrides["diagnosis"])
    assert quick.samples == 10_000 and st.labels == "onset"
    # the quick scale's samples come from many runs with few windows each: at most
    # fault_windows_per_run (25) of each fault run's 201 onset windows
    cap = st.fault_windows_per_run
    assert cap == 25 and st.normal_windows == "time-matched"
    d = design_runs(Scenario(), st, quick.samples, 0)
    assert np.bincount(d.label).tolist() == [quick.samples // 4] * 4
    assert np.bincount(d.run[d.label > 0]).max() <= cap
    per_class, normal = _runs_by_the_documented_rule(st, quick.samples, cap)
    assert np.bincount(d.run_class).tolist() == [normal] + [per_class] * 3
    # "10,000 samples from 364 runs", "scored on 89-92 test runs" (docs/diagnosis.md)
    assert len(d.specs) == 3 * per_class + normal == 364
    train, test = split_indices(d.label, d.run, d.run_class, "run", st.test_fraction, 0)
    assert 89 <= np.unique(d.run[test]).size <= 92
    # without the cap the same samples come from the 201 windows of far fewer runs
    full = design_runs(Scenario(), DiagnosisSettings(), quick.samples, 0)
    per_full, normal_full = _runs_by_the_documented_rule(DiagnosisSettings(), quick.samples,
                                                         201)
    assert np.bincount(full.run_class).tolist() == [normal_full] + [per_full] * 3
    assert per_class > 5 * per_full
    with pytest.raises(ConfigError, match="--scale"):
        rp.scale_plan("huge")


def test_config_precedence(tmp_path):
    """defaults < scale plan < configuration file < seed argument."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("[simulation]\nseed = 5\nduration_s = 2.5\n[diagnosis]\nnn_train_runs = 3\n")
    plan = rp.scale_plan("smoke")
    scenario, sections = rp.load_config(cfg, plan, seed=7)
    assert scenario.simulation.seed == 7
    assert scenario.simulation.duration_s == 2.5            # file wins over the plan
    assert sections["diagnosis"].nn_train_runs == 3         # file wins over the plan
    assert sections["diagnosis"].min_runs_per_class == 2    # plan, file silent
    assert {"observers", "diagnosis", "control"} <= set(sections)


def test_unknown_config_key_refused(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[diagnosis]\nno_such_key = 1\n")
    with pytest.raises(ConfigError):
        rp.load_config(cfg, rp.scale_plan("quick"), seed=0)


def test_commit_dir_replaces_only_whole(tmp_path):
    final = tmp_path / "out"
    final.mkdir()
    (final / "old.txt").write_text("old")
    tmp = tmp_path / ".out.partial-x"
    tmp.mkdir()
    (tmp / "new.txt").write_text("new")
    rp._commit_dir(tmp, final)
    assert sorted(p.name for p in final.iterdir()) == ["new.txt"]
    assert not tmp.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_stale_partials_removed(tmp_path):
    final = tmp_path / "out"
    for name in (".out.partial-abc", ".out.old-def", ".other.partial-x"):
        (tmp_path / name).mkdir()
    rp._clean_stale(final)
    assert [p.name for p in tmp_path.iterdir()] == [".other.partial-x"]


def test_bad_arguments_write_nothing(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="--out"):
        rp.reproduce(f, scale="smoke", progress=False)
    with pytest.raises(ConfigError, match="--seed"):
        rp.reproduce(tmp_path / "o", scale="smoke", seed=-1, progress=False)
    with pytest.raises(ConfigError, match="^--control-campaign: expected a finished control"):
        rp.reproduce(tmp_path / "o", scale="smoke", progress=False, control_campaign=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_reference_family_outside_the_limits_refused_before_any_stage(tmp_path):
    cfg = tmp_path / "c.toml"
    for text in ('[trajectory]\namplitude_scale = [0.75, 3.0]\n',   # used by the diagnosis
                 '[trajectory]\nvariation = "per-run"\namplitude_scale = [0.75, 3.0]\n'
                 '[diagnosis]\nmotion = "fixed"\n'):                 # used by the others
        cfg.write_text(text)
        with pytest.raises(ConfigError, match=r"trajectory\.amplitude_scale: .*joint 3"):
            rp.reproduce(tmp_path / "o", scale="smoke", config=cfg, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]
