"""Stand-ins for the report tests: a metrics dictionary shaped like reproduce()'s and PNGs.

The numbers are arbitrary test values, not results; they only exercise the report.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import pytest

CLASSES = ("normal", "actuator", "sensor", "actuator-sensor")


def tiny_png(path: Path, width: int = 8, height: int = 6, rgb=(30, 90, 200)) -> Path:
    """A valid RGB PNG of one colour (no matplotlib needed)."""
    row = b"\x00" + bytes(rgb) * width
    raw = row * height

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
    path.write_bytes(png)
    return path


def _acc(values):
    d = dict(zip(CLASSES, values))
    d["average"] = sum(values) / 4
    return d


def fake_metrics(detection: bool = False) -> dict:
    """A metrics dict with the structure reproduce() writes (values are test values)."""
    from robofdc.report import paper
    obs = {}
    for name, vals in {"VSO": (0.9, 0.5, 0.4, 0.45), "HVSO": (0.92, 0.6, 0.5, 0.5),
                       "NHVSO": (0.95, 0.7, 0.6, 0.6), "ANHVSO": (0.99, 0.9, 0.8, 0.85)}.items():
        obs[name] = {"accuracy": _acc(vals), "confusion": [[10, 0, 0, 0]] * 4,
                     "svm_converged": True,
                     "baselines": {"cart": {"accuracy": _acc(vals), "train_samples": 100,
                                            "confusion": [[1]]}}}
    ctl = {}
    for i, name in enumerate(("VSC", "BVSC", "FBVSC", "MFBVSC", "AMFBVSC")):
        ctl[name] = {}
        for cond in ("normal",) + CLASSES[1:]:
            v = 0.0 if cond == "normal" else 1e-4 * (5 - i)
            ctl[name][cond] = {"at_fault_joint": {"max_position_difference_rad": v,
                                                  "rms_position_difference_rad": v / 2,
                                                  "chattering_index": 0.1},
                               "finite": True}
    m = {
        "schema": "robofdc.reproduce/1", "scale": "test", "seed": 0,
        "plan": {"name": "test", "samples": 400},
        "stages": {"simulate": {"status": "ok"}, "diagnosis": {"status": "ok"},
                   "control": {"status": "ok"},
                   "detection": ({"status": "ok"} if detection else
                                 {"status": "missing", "reason": "stand-in: no detection"}),
                   "report": {"status": "ok"}},
        "diagnosis": {"samples": 400, "split": "run", "kernel": "linear",
                      "dataset": {"train_samples": 300, "test_samples": 100, "runs": 8,
                                  "runs_in_both": 0},
                      "observers": obs},
        "control": {"metrics": ctl, "meta": {"conditions": ["normal", *CLASSES[1:]],
                                             "fault_joints": [2], "observer": "ANHVSO",
                                             "difference_window_s": [1.0, 3.0]}},
        "paper": paper.as_json(),
        "config_toml": "[simulation]\nseed = 0\n",
        "run_info": {"stage_wall_s": {"simulate": 1.0}, "total_wall_s": 2.0,
                     "peak_rss_mib": 100.0, "versions": {"numpy": "x"},
                     "git_commit": "unknown"},
    }
    if detection:
        m["detection"] = {
            "observer": "ANHVSO", "threshold": 3.0,
            "settings": {"quantile": 0.999, "window_ticks": 100, "hop_ticks": 5,
                         "calibration_runs": 2, "fault_joints": [2]},
            "per_class": {k: {"runs": 1, "detection_rate": 1.0,
                              "detection_delay_median_s": 0.0425,
                              "detection_delay_max_s": 0.05,
                              "false_alarm_fraction_before_onset": 0.0,
                              "isolation_accuracy": 1.0,
                              "magnitude_error_mean_Nm": -0.01,
                              "magnitude_abs_error_bias_corrected_mean_Nm": 0.02}
                          for k in CLASSES[1:]},
            "normal": {"false_alarm_fraction": 0.001, "false_alarms_per_s": 0.1,
                       "false_alarm_fraction_all_normal_windows": 0.001},
            "roc": {k: {"auc": 0.99, "fpr": [0.0, 1.0], "tpr": [0.0, 1.0]} for k in CLASSES[1:]}}
    return m


@pytest.fixture
def make_metrics():
    return fake_metrics


@pytest.fixture
def metrics():
    return fake_metrics()


@pytest.fixture
def figure_files(tmp_path):
    from robofdc.report.html import FIGURES
    d = tmp_path / "figs"
    d.mkdir()
    return {name: tiny_png(d / name) for name, _ in FIGURES}
