"""Pieces of robofdc.experiments.reproduce that need no simulation."""

import pytest

from robofdc.errors import ConfigError
from robofdc.experiments import reproduce as rp


def test_scale_plans():
    from robofdc.diagnosis import PAPER_SAMPLES, DiagnosisSettings, design_runs
    from robofdc.scenario import Scenario
    assert rp.scale_plan("paper").samples == PAPER_SAMPLES == 2_000_000
    quick = rp.scale_plan("quick")
    # the quick scale's samples come from many runs with few windows each
    d = design_runs(Scenario(), DiagnosisSettings(**quick.overrides["diagnosis"]),
                    quick.samples, 0)
    assert quick.samples == 10_000 and len(d.specs) == 364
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
