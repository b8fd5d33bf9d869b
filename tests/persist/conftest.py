"""Shared fixtures of the model-file and log tests."""

import contextlib
import io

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
min_fault_s = 0.01
nn_train_runs = 2
min_runs_per_class = 3
motion = "fixed"
baselines = []
save_dataset = false
figures = false
detectability_runs = 0
[fault]
actuator_Nm = 5.0  # the size of the log tests' recording (trained, not extrapolated)
"""


@pytest.fixture(scope="session")
def tiny_toml() -> str:
    """A diagnosis configuration small enough to train in seconds (window 20 ticks,
    hop 2, warm-up 100 at 1 kHz), on the one [trajectory] reference that the
    recordings classified with it follow too (``motion = "fixed"``: a network trained
    on 2 runs does not carry over to other members of the reference family).
    ``min_fault_s = 0.01``: an onset window needs 10 faulty ticks of its 20, so each
    fault run gives about five (with the default 0.1 s, clamped to the window, only
    the window that starts at the onset: 3,496 runs for 2000 samples instead of 301)."""
    return TINY


@pytest.fixture(scope="session")
def cli_model(tmp_path_factory, tiny_toml):
    """``robofdc diagnose --save-model`` of :func:`tiny_toml` (2000 samples, seed 1), run
    once for the model-file tests (the file against the library's model) and the log
    tests (the model the recordings are classified with): ``dir`` (holding only the
    configuration, ``out`` and ``cli.rfdc``), ``cfg``, ``model``, the exit status
    ``rc`` and what the command printed, ``stdout``."""
    d = tmp_path_factory.mktemp("cli_model")
    cfg = d / "tiny.toml"
    cfg.write_text(tiny_toml)
    model = d / "cli.rfdc"
    printed = io.StringIO()
    from robofdc.cli import main
    with contextlib.redirect_stdout(printed):
        rc = main(["diagnose", "--config", str(cfg), "--samples", "2000", "--seed", "1",
                   "--out", str(d / "out"), "--save-model", str(model)])
    return {"dir": d, "cfg": cfg, "model": model, "rc": rc, "stdout": printed.getvalue()}
