"""Fault diagnosis from residual energies (paper Sec. 3.2, 4.1-4.2, Table 3, Figs. 3-7).

Pipeline (``docs/diagnosis.md`` gives the reasoning behind every choice)::

    design runs -> simulate (closed loop, numba batch) -> run the four observers
    offline on (y, tau_meas) -> residual energies per window (Eq. 23) -> split
    (by run, or the paper's random split) -> SVM per observer + baselines -> metrics,
    figures (Figs. 3-7), Table 3

* :mod:`~robofdc.diagnosis.settings` -- ``[diagnosis]`` (:class:`DiagnosisSettings`),
  the command's configuration schema, the checks made before any simulation;
* :mod:`~robofdc.diagnosis.design` -- which runs and windows (:func:`design_runs`,
  onset / post-onset labels, :func:`candidate_windows`);
* :mod:`~robofdc.diagnosis.dataset` -- simulation, observers, features
  (:func:`generate_dataset`), the figure runs, ``dataset.parquet``;
* :mod:`~robofdc.diagnosis.evaluation` -- split, SVM and baselines, Table 3;
* :mod:`~robofdc.diagnosis.figures` -- Figs. 3-7.

The command itself, which writes every output, is
:func:`robofdc.experiments.diagnose.run_diagnosis`.
"""

from robofdc.diagnosis.dataset import (FAULT_KINDS_ORDER, Dataset, ObserverFactory,
                                       dataset_columns, dataset_metadata, default_observers,
                                       example_runs, generate_dataset, motion_summary,
                                       read_dataset)
from robofdc.diagnosis.design import (NORMAL_RUN_EVERY, RunDesign, candidate_windows,
                                      design_runs)
from robofdc.diagnosis.evaluation import (PAPER_TABLE3, evaluate, format_table3,
                                          score_saved_dataset, split_indices, split_summary,
                                          stratified_subset)
from robofdc.diagnosis.figures import plot_confusion, plot_energies, plot_residuals
from robofdc.diagnosis.settings import (CONFIG_SECTIONS, LABELLINGS, MOTIONS, OBSERVERS,
                                        PAPER_SAMPLES, QUICK_SAMPLES, SPLITS, DiagnosisSettings,
                                        check_kernels, check_references, check_samples,
                                        check_time_base, config_schema, config_toml)

__all__ = ["CONFIG_SECTIONS", "Dataset", "DiagnosisSettings", "FAULT_KINDS_ORDER",
           "LABELLINGS", "MOTIONS", "NORMAL_RUN_EVERY", "OBSERVERS", "ObserverFactory",
           "PAPER_SAMPLES", "PAPER_TABLE3", "QUICK_SAMPLES", "RunDesign", "SPLITS",
           "candidate_windows", "check_kernels", "check_references", "check_samples",
           "check_time_base", "config_schema", "config_toml", "dataset_columns",
           "dataset_metadata", "default_observers", "design_runs", "evaluate", "example_runs",
           "format_table3", "generate_dataset", "motion_summary", "plot_confusion",
           "plot_energies", "plot_residuals", "read_dataset", "score_saved_dataset",
           "split_indices", "split_summary", "stratified_subset"]
