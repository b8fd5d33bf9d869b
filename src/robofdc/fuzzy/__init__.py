"""Fast Mamdani fuzzy inference and the paper's rule tables (Tables 1 and 2).

:mod:`robofdc.fuzzy.system` holds fuzzy systems as data (:class:`FuzzySystem`),
:mod:`robofdc.fuzzy.tables` the paper's two (:func:`table1_anhvso`, :func:`table2_pd`);
:mod:`robofdc.fuzzy.engine` evaluates them, from Python on arrays of any shape
(:func:`evaluate`) or from ``numba.njit`` kernels (:func:`evaluate_scalar`,
:func:`evaluate_batch`) on the arrays of :meth:`FuzzySystem.compiled`.
"""

from __future__ import annotations

from robofdc.fuzzy.engine import (
    CompiledFuzzy,
    evaluate,
    evaluate_batch,
    evaluate_scalar,
)
from robofdc.fuzzy.system import (
    FuzzySet,
    FuzzySystem,
    FuzzyVariable,
    rules_from_labels,
    triangle_partition,
)
from robofdc.fuzzy.tables import table1_anhvso, table2_pd

__all__ = [
    "CompiledFuzzy",
    "FuzzySet",
    "FuzzySystem",
    "FuzzyVariable",
    "evaluate",
    "evaluate_batch",
    "evaluate_scalar",
    "rules_from_labels",
    "table1_anhvso",
    "table2_pd",
    "triangle_partition",
]
