"""Data-set design (labels vs onsets, exact class sizes) and the train/test splits."""

import numpy as np
import pytest

from robofdc.config import build_sections, scenario_from_sections, SCENARIO_SECTIONS
from robofdc.diagnosis import (DiagnosisSettings, design_runs, split_indices)


def _scenario(duration_s=2.0):
    return scenario_from_sections(build_sections({"simulation": {"duration_s": duration_s}},
                                                 SCENARIO_SECTIONS))


SETTINGS = DiagnosisSettings(window_s=0.05, hop_s=0.002, warmup_s=0.2, onset_min_s=0.5,
                             onset_max_s=1.2, min_runs_per_class=6, labels="post-onset")
ONSET = DiagnosisSettings(window_s=0.1, hop_s=0.001, warmup_s=0.2, onset_min_s=0.5,
                          onset_max_s=1.2, min_runs_per_class=6, labels="onset",
                          min_fault_s=0.04)


def test_design_has_exact_class_sizes_and_onset_consistent_labels():
    d = design_runs(_scenario(), SETTINGS, 8000, seed=3)
    assert np.bincount(d.label, minlength=4).tolist() == [2000] * 4
    assert np.bincount(d.run_class, minlength=4).min() >= 6
    onset = np.array([s.onset_s for s in d.specs])
    t0 = d.start * d.dt
    t1 = (d.start + d.window - 1) * d.dt
    faulty = d.run_class[d.run] > 0
    # A fault label only after the onset, with the run's class; a normal window of a
    # fault run lies wholly before the onset; nothing before the warm-up.
    assert np.all(t0[d.label > 0] >= onset[d.run[d.label > 0]] - 1e-12)
    assert np.all(d.label[d.label > 0] == d.run_class[d.run[d.label > 0]])
    pre = faulty & (d.label == 0)
    assert np.all(t1[pre] < onset[d.run[pre]])
    assert t0.min() >= SETTINGS.warmup_s - 1e-12
    assert np.all(d.start + d.window <= d.n_steps)
    # Faults are drawn on several joints with both signs.
    act = [s.actuator_Nm for s in d.specs if s.kind == "actuator"]
    assert min(act) < 0 < max(act)
    assert len({s.joint for s in d.specs if s.kind != "none"}) > 1
    # Same seed, same design.
    d2 = design_runs(_scenario(), SETTINGS, 8000, seed=3)
    assert np.array_equal(d.start, d2.start) and np.array_equal(d.run, d2.run)


def test_onset_labels_keep_windows_holding_the_onset_and_enough_fault():
    sc = _scenario()
    d = design_runs(sc, ONSET, 8000, seed=3)
    assert np.bincount(d.label, minlength=4).tolist() == [2000] * 4
    # runs end after the last possible onset window, not at the scenario's 2 s
    assert d.n_steps == 1200 + 100 + 1 < sc.simulation.n_steps
    on = np.array([int(np.ceil(s.onset_s / d.dt - 1e-9)) for s in d.specs])[d.run]
    f = d.label > 0
    assert np.all(d.start[f] <= on[f])                      # the onset is inside ...
    assert np.all(d.start[f] + d.window - on[f] >= 40)      # ... with >= 40 faulty ticks
    assert np.all(d.label[f] == d.run_class[d.run[f]])
    pre = (d.run_class[d.run] > 0) & ~f
    assert np.all(d.start[pre] + d.window <= on[pre])       # normal: wholly before
    # runs are ordered by the ticks they need, and no window ends after its run's end
    assert np.all(np.diff(d.run_steps) >= 0)
    assert np.all(d.start + d.window <= d.run_steps[d.run])
    assert d.run_steps[d.run_class > 0].max() <= d.n_steps
    # every admissible start position of the onset in the window is drawn
    offset = on[f] - d.start[f]
    assert offset.min() == 0 and offset.max() == 60
    # about (window - min_fault) / hop + 1 = 61 fault windows per fault run: few runs
    runs_per_class = np.bincount(d.run_class, minlength=4)
    assert runs_per_class[1] <= int(np.ceil(1.1 * 2000 / 61)) + 1


def test_split_by_run_has_no_group_overlap():
    d = design_runs(_scenario(), SETTINGS, 8000, seed=4)
    train, test = split_indices(d.label, d.run, d.run_class, "run", 0.25, seed=0)
    assert np.intersect1d(d.run[train], d.run[test]).size == 0
    assert train.size + test.size == d.label.size
    assert np.union1d(train, test).size == d.label.size
    for c in range(4):  # every class on both sides, near the asked share
        frac = np.mean(d.label[test] == c) * test.size / np.sum(d.label == c)
        assert 0.1 < frac < 0.45


def test_random_split_is_exact_and_stratified():
    d = design_runs(_scenario(), SETTINGS, 8000, seed=5)
    train, test = split_indices(d.label, d.run, d.run_class, "random", 0.25, seed=0)
    assert np.bincount(d.label[test], minlength=4).tolist() == [500] * 4
    assert np.bincount(d.label[train], minlength=4).tolist() == [1500] * 4
    # The paper's split puts windows of the same runs on both sides (the leak).
    assert np.intersect1d(d.run[train], d.run[test]).size > 0


def test_design_refuses_bad_sizes():
    from robofdc.errors import ConfigError
    with pytest.raises(ConfigError, match="multiple of 4"):
        design_runs(_scenario(), SETTINGS, 1002, seed=0)
    with pytest.raises(ConfigError, match="window_s"):
        design_runs(_scenario(0.3), SETTINGS, 1000, seed=0)


def test_fault_sizes_over_a_range_only_when_asked():
    """``fault_size_max``: the default keeps the paper's single size and the design it
    had; a range draws each run's factor log-uniformly, one factor for both parts of an
    actuator-sensor fault."""
    import dataclasses
    one = design_runs(_scenario(), SETTINGS, 8000, seed=3)
    sizes = {abs(s.actuator_Nm) for s in one.specs if s.kind != "none"}
    assert sizes == {0.2}
    wide = design_runs(_scenario(), dataclasses.replace(SETTINGS, fault_size_max=25.0),
                       8000, seed=3)
    f = np.array([abs(s.actuator_Nm) / 0.2 for s in wide.specs if s.kind != "none"])
    g = np.array([abs(s.sensor_deg) / 0.015 for s in wide.specs if s.kind != "none"])
    np.testing.assert_allclose(f, g, rtol=1e-12)
    assert f.min() >= 1.0 and f.max() <= 25.0
    # log-uniform: log f / log 25 uniform on [0, 1] (a few dozen runs)
    u = np.log(f) / np.log(25.0)
    assert 0.3 < u.mean() < 0.7 and np.ptp(u) > 0.6
    with pytest.raises(Exception, match="fault_size_max"):
        dataclasses.replace(SETTINGS, fault_size_max=0.5)
