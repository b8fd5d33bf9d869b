"""Provenance of a run: package versions, git commit, wall times split from metrics."""

from robofdc import provenance as pv


def test_split_timings_moves_wall_times_only():
    m = {"samples": 4, "timings_s": {"a": 1.0},
         "observers": {"VSO": {"accuracy": {"normal": 1.0}, "svm_fit_s": 2.0,
                               "baselines": {"knn": {"fit_s": 3.0, "predict_s": 4.0,
                                                     "accuracy": {}}}}},
         "dataset": {"dt_s": 0.001}}
    rest, times = pv.split_timings(m)
    assert rest == {"samples": 4, "observers": {"VSO": {"accuracy": {"normal": 1.0},
                                                        "baselines": {"knn": {"accuracy": {}}}}},
                    "dataset": {"dt_s": 0.001}}
    assert times == {"timings_s": {"a": 1.0},
                     "observers": {"VSO": {"svm_fit_s": 2.0,
                                           "baselines": {"knn": {"fit_s": 3.0, "predict_s": 4.0}}}}}


def test_git_commit_outside_a_checkout(tmp_path):
    assert pv.git_commit(tmp_path) == "unknown"


def test_versions_recorded():
    v = pv.package_versions()
    assert set(pv.VERSION_PACKAGES) == set(v)
    assert v["numpy"] != "not installed"
