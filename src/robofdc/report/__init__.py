"""Reports of a reproduction run: the paper's quoted numbers and the HTML report.

* :mod:`robofdc.report.paper` -- the paper's Table 3, Table 4 and FTC deviations, as
  quoted data (never an input of the pipeline);
* :mod:`robofdc.report.html` -- the self-contained HTML report (figures embedded as
  base64 PNG, inline CSS, no network, no script).

The pipeline that fills the report is :func:`robofdc.experiments.reproduce.reproduce`.
"""

from robofdc.report import paper
from robofdc.report.html import FIGURES, render, write

__all__ = ["FIGURES", "paper", "render", "write"]
