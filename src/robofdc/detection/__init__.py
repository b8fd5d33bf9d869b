"""Residual-based fault detection, isolation and estimation.

* :mod:`~robofdc.detection.metrics` -- the threshold detector on windowed residual
  energies and its metrics (calibration, detection delay, false alarms, isolation,
  magnitude error, ROC); the definitions are written there;
* :mod:`~robofdc.detection.experiment` -- the detection experiment of ``robofdc
  reproduce`` (:func:`detection_experiment`): the ANHVSO detector scored per fault
  class on simulated runs.
"""

from robofdc.detection.experiment import (DETECTION_HOP_S, DETECTION_QUANTILE,
                                          DETECTION_SETTLE_S, detection_experiment)
from robofdc.detection.metrics import (REFERENCE_FLOOR, ROC_EDGES, Calibration, RunMetrics,
                                       Windows, calibrate, magnitude_error,
                                       roc_from_histograms, run_metrics, score_bins,
                                       statistic, window_energies, window_labels)

__all__ = ["Calibration", "DETECTION_HOP_S", "DETECTION_QUANTILE", "DETECTION_SETTLE_S",
           "REFERENCE_FLOOR", "ROC_EDGES", "RunMetrics", "Windows", "calibrate",
           "detection_experiment", "magnitude_error", "roc_from_histograms", "run_metrics",
           "score_bins", "statistic", "window_energies", "window_labels"]
