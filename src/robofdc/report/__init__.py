"""Reports of a reproduction run: the paper's quoted numbers, the comparison, the HTML.

* :mod:`robofdc.report.paper` -- the paper's Table 3, Table 4 and FTC deviations, as
  quoted data (never an input of the pipeline);
* :mod:`robofdc.report.compare` -- our numbers against the quoted ones
  (:func:`compare_with_paper`) and the plain-text summary (:func:`summary_table`);
* :mod:`robofdc.report.html` -- the self-contained HTML report (figures embedded as
  base64 PNG, inline CSS, no network, no script).

Everything here works on the metrics dictionary alone (no simulation, no model): the
pipeline that fills it is :func:`robofdc.experiments.reproduce.reproduce`.
"""

from robofdc.report import paper
from robofdc.report.compare import compare_with_paper, summary_table
from robofdc.report.html import FIGURES, render, write

__all__ = ["FIGURES", "compare_with_paper", "paper", "render", "summary_table", "write"]
