"""Shared fixtures of the model-file and log tests."""

import pytest

TINY = """
[simulation]
duration_s = 0.6
[model]
source = "scaled"  # identification needs more than two 0.6 s runs
[diagnosis]
window_s = 0.02
hop_s = 0.002
warmup_s = 0.1
onset_min_s = 0.2
onset_max_s = 0.3
nn_train_runs = 2
min_runs_per_class = 3
motion = "fixed"
baselines = []
save_dataset = false
figures = false
detectability_runs = 0
"""


@pytest.fixture(scope="session")
def tiny_toml() -> str:
    """A diagnosis configuration small enough to train in seconds (window 20 ticks,
    hop 2, warm-up 100 at 1 kHz), on the one [trajectory] reference that the
    recordings classified with it follow too (``motion = "fixed"``: a network trained
    on 2 runs does not carry over to other members of the reference family)."""
    return TINY
