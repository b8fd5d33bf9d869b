"""Fuzzy systems as data: variables, sets and rules, separate from evaluation.

A :class:`FuzzySystem` plays the part of scikit-fuzzy's ``ControlSystem``: it holds
the definition of a two-input (error ``e``, change of error ``e_dot``), one-output
Mamdani system and validates it at construction. :meth:`FuzzySystem.compiled` turns
it into the arrays that :mod:`robofdc.fuzzy.engine` evaluates (the part of
``ControlSystemSimulation``); the system itself holds no evaluation state.
:func:`to_skfuzzy` builds the equivalent scikit-fuzzy system (the tests' reference).

The paper's two systems are in :mod:`robofdc.fuzzy.tables`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from robofdc.errors import bad
from robofdc.fuzzy.engine import SHAPE_CODES, CompiledFuzzy, sample_membership
from robofdc.fuzzy.envelope import prefix_tables

__all__ = [
    "FuzzySet",
    "FuzzySystem",
    "FuzzyVariable",
    "rules_from_labels",
    "to_skfuzzy",
    "triangle_partition",
]


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise bad(name, "a finite number", value) from None
    if not math.isfinite(v):
        raise bad(name, "a finite number", value)
    return v


@dataclass(frozen=True)
class FuzzySet:
    """One linguistic value: a name and a membership function.

    Parameters
    ----------
    name : str
        Linguistic label, e.g. ``"NeH"``.
    shape : {"tri", "gauss"}
        ``"tri"``: triangle with feet ``a``, ``c`` and peak ``b``, ``a <= b <= c``,
        ``a < c``; ``a == b`` or ``b == c`` makes a half triangle, used at a universe
        edge as a shoulder (inputs are clamped to the universe, so the edge set stays
        at its edge value beyond it). ``"gauss"``: ``exp(-(x - mean)^2 / (2 sigma^2))``.
    params : tuple of float
        ``(a, b, c)`` for ``"tri"``, ``(mean, sigma)`` with ``sigma > 0`` for
        ``"gauss"``, in the unit of the variable.
    """

    name: str
    shape: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise bad("FuzzySet.name", "a non-empty string", self.name)
        if self.shape not in SHAPE_CODES:
            raise bad(f"{self.name}.shape", "one of 'tri', 'gauss'", self.shape)
        params = tuple(_finite(f"{self.name}.params", p) for p in np.ravel(self.params))
        if self.shape == "tri":
            if len(params) != 3:
                raise bad(f"{self.name}.params", "3 numbers (a, b, c)", self.params)
            a, b, c = params
            if not (a <= b <= c and a < c):
                raise bad(f"{self.name}.params", "a <= b <= c with a < c", self.params)
        else:
            if len(params) != 2:
                raise bad(f"{self.name}.params", "2 numbers (mean, sigma)", self.params)
            if not params[1] > 0.0:
                raise bad(f"{self.name}.params", "sigma > 0", self.params)
        object.__setattr__(self, "params", params)

    @property
    def centre(self) -> float:
        """Peak of the set (``b`` of a triangle, ``mean`` of a Gaussian)."""
        return self.params[1] if self.shape == "tri" else self.params[0]


@dataclass(frozen=True)
class FuzzyVariable:
    """A fuzzy variable: universe and linguistic values.

    Parameters
    ----------
    name : str
        Variable name, e.g. ``"e"``.
    universe : tuple of float
        ``(lo, hi)``, ``lo < hi``, in ``unit``.
    sets : tuple of FuzzySet
        At least one set, unique names, each centred inside the universe.
    unit : str, optional
        Unit of the universe and the set parameters (documentation only).
    """

    name: str
    universe: tuple[float, float]
    sets: tuple[FuzzySet, ...]
    unit: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise bad("FuzzyVariable.name", "a non-empty string", self.name)
        u = tuple(self.universe) if np.ndim(self.universe) == 1 else ()
        if len(u) != 2:
            raise bad(f"{self.name}.universe", "(lo, hi)", self.universe)
        lo = _finite(f"{self.name}.universe", u[0])
        hi = _finite(f"{self.name}.universe", u[1])
        if not lo < hi:
            raise bad(f"{self.name}.universe", "lo < hi", self.universe)
        object.__setattr__(self, "universe", (lo, hi))
        sets = tuple(self.sets) if isinstance(self.sets, (tuple, list)) else ()
        if not sets or not all(isinstance(s, FuzzySet) for s in sets):
            raise bad(f"{self.name}.sets", "a non-empty sequence of FuzzySet", self.sets)
        names = [s.name for s in sets]
        if len(set(names)) != len(names):
            raise bad(f"{self.name}.sets", "unique set names", names)
        for s in sets:
            if not lo <= s.centre <= hi:
                raise bad(f"{self.name}.{s.name}", f"a centre in [{lo}, {hi}]", s.centre)
        object.__setattr__(self, "sets", sets)

    @property
    def labels(self) -> tuple[str, ...]:
        """Set names in order."""
        return tuple(s.name for s in self.sets)


@dataclass(frozen=True)
class FuzzySystem:
    """A two-input, one-output Mamdani rule table.

    Parameters
    ----------
    e : FuzzyVariable
        First input, the error; ``n_e`` sets.
    e_dot : FuzzyVariable
        Second input, the change of error; ``n_de`` sets.
    out : FuzzyVariable
        Output; ``n_out`` sets.
    rules : array_like of int, shape (n_e, n_de)
        ``rules[i, j]`` is the index in ``out.sets`` of the consequent of "if e is
        ``e.sets[i]`` and e_dot is ``e_dot.sets[j]``", or -1 for no rule. Stored as a
        tuple of tuples; :attr:`rules_array` gives the array.
    n_points : int, optional
        Points of the discretised output universe used by the centroid
        (``numpy.linspace(lo, hi, n_points)``), at least 2; default 1001. Accuracy
        against the continuous centroid improves as ``1 / n_points**2``, cost grows
        as ``n_points``.
    name : str, optional
        Label for messages and reports.

    Notes
    -----
    Inference: AND = min, implication = min (clipping), aggregation = max, centroid
    defuzzification; inputs are clamped to their universes. See
    :mod:`robofdc.fuzzy.engine`.
    """

    e: FuzzyVariable
    e_dot: FuzzyVariable
    out: FuzzyVariable
    rules: tuple[tuple[int, ...], ...]
    n_points: int = 1001
    name: str = "fuzzy"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for label in ("e", "e_dot", "out"):
            if not isinstance(getattr(self, label), FuzzyVariable):
                raise bad(f"{self.name}.{label}", "a FuzzyVariable", getattr(self, label))
        if (
            isinstance(self.n_points, bool)
            or not isinstance(self.n_points, (int, np.integer))
            or self.n_points < 2
        ):
            raise bad(f"{self.name}.n_points", "an integer >= 2", self.n_points)
        object.__setattr__(self, "n_points", int(self.n_points))
        shape = (len(self.e.sets), len(self.e_dot.sets))
        try:
            r = np.asarray(self.rules)
        except ValueError:
            raise bad(
                f"{self.name}.rules", f"an integer matrix of shape {shape}", self.rules
            ) from None
        if r.shape != shape:
            raise bad(f"{self.name}.rules", f"an integer matrix of shape {shape}", r.shape)
        if r.dtype.kind not in "iu":
            if r.dtype.kind != "f" or not np.all(np.isfinite(r)) or not np.all(r == np.round(r)):
                raise bad(f"{self.name}.rules", "integer set indices", r.dtype.name)
        n_out = len(self.out.sets)
        bad_cells = np.argwhere((r < -1) | (r >= n_out))
        if bad_cells.size:
            i, j = bad_cells[0]
            raise bad(
                f"{self.name}.rules[{i}][{j}]", f"an index in -1..{n_out - 1}", r[i, j].item()
            )
        object.__setattr__(self, "rules", tuple(tuple(int(v) for v in row) for row in r))
        # Sampling the output sets is part of validation (each must show on the grid),
        # so the arrays are built here, once.
        self._cache["compiled"] = self._compile()

    @property
    def rules_array(self) -> np.ndarray:
        """Rule table, ndarray of shape (n_e, n_de), int64 (a copy)."""
        return np.array(self.rules, dtype=np.int64)

    @property
    def out_grid(self) -> np.ndarray:
        """Discretised output universe, ndarray of shape (n_points,), in ``out.unit``."""
        lo, hi = self.out.universe
        return np.linspace(lo, hi, self.n_points)

    def rule_labels(self) -> tuple[tuple[str, ...], ...]:
        """Rule table as output set names (``""`` for no rule), rows = ``e`` sets."""
        labels = self.out.labels
        return tuple(tuple(labels[k] if k >= 0 else "" for k in row) for row in self.rules)

    def compiled(self) -> CompiledFuzzy:
        """The arrays evaluated by :mod:`robofdc.fuzzy.engine` (built at construction).

        Returns
        -------
        CompiledFuzzy
            float64 / int64 arrays, read-only; see :class:`CompiledFuzzy`.
        """
        return self._cache["compiled"]

    def _compile(self) -> CompiledFuzzy:
        def inputs(var: FuzzyVariable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            kind = np.array([SHAPE_CODES[s.shape] for s in var.sets], dtype=np.int64)
            params = np.zeros((len(var.sets), 3))
            for k, s in enumerate(var.sets):
                params[k, : len(s.params)] = s.params
            return np.array(var.universe, dtype=np.float64), kind, params

        x = self.out_grid
        mf = np.stack([sample_membership(s.shape, s.params, x) for s in self.out.sets])
        for s, row in zip(self.out.sets, mf):
            if not row.max() > 0.0:
                raise bad(
                    f"{self.name}.n_points",
                    f"a grid on which set {s.name} is nonzero",
                    self.n_points,
                )
        peak = np.argmax(mf, axis=1).astype(np.int64)
        first = np.array([np.flatnonzero(row > 0.0)[0] for row in mf], dtype=np.int64)
        last = np.array([np.flatnonzero(row > 0.0)[-1] for row in mf], dtype=np.int64)
        for s, row, pk in zip(self.out.sets, mf, peak):
            # The engine's crossing search relies on unimodal sampled sets; triangles
            # and Gaussians are, this guards future shapes.
            if np.any(np.diff(row[: pk + 1]) < 0.0) or np.any(np.diff(row[pk:]) > 0.0):
                raise bad(f"{self.name}.out.{s.name}", "a unimodal set", s.params)
        arrays = (
            *inputs(self.e),
            *inputs(self.e_dot),
            self.rules_array,
            np.array(self.out.universe, dtype=np.float64),
            x,
            mf,
            first,
            last,
            peak,
            *prefix_tables(x, mf, peak),
        )
        for a in arrays:
            a.setflags(write=False)
        return CompiledFuzzy(*arrays)


def triangle_partition(
    universe: tuple[float, float], labels: Sequence[str]
) -> tuple[FuzzySet, ...]:
    """Evenly spaced triangular sets covering a universe (a fuzzy partition).

    Peaks at ``numpy.linspace(lo, hi, len(labels))``; each triangle's feet are at the
    neighbouring peaks, and the first and last sets are half triangles with their peak
    at the universe edge (shoulders, since inputs are clamped). Memberships sum to 1
    everywhere in the universe; adjacent sets cross at 0.5.

    Parameters
    ----------
    universe : tuple of float
        ``(lo, hi)``.
    labels : sequence of str
        Set names from low to high, at least 2.

    Returns
    -------
    tuple of FuzzySet
    """
    if len(labels) < 2:
        raise bad("labels", "at least 2 set names", labels)
    lo, hi = (float(v) for v in universe)
    peaks = np.linspace(lo, hi, len(labels))
    n = len(labels) - 1
    return tuple(
        FuzzySet(
            name,
            "tri",
            (float(peaks[max(k - 1, 0)]), float(peaks[k]), float(peaks[min(k + 1, n)])),
        )
        for k, name in enumerate(labels)
    )


def rules_from_labels(table: Sequence[Sequence[str]], out_labels: Sequence[str]) -> np.ndarray:
    """Map a table of output set names to set indices.

    Parameters
    ----------
    table : sequence of sequence of str, shape (n_e, n_de)
        Output set names; ``""`` for no rule.
    out_labels : sequence of str
        Output set names in index order.

    Returns
    -------
    ndarray of shape (n_e, n_de), int64
        Indices into ``out_labels``, -1 for no rule.
    """
    index = {name: k for k, name in enumerate(out_labels)}
    index[""] = -1
    rows = []
    for i, row in enumerate(table):
        out_row = []
        for j, cell in enumerate(row):
            if cell not in index:
                raise bad(f"rules[{i}][{j}]", f"one of {tuple(out_labels)}", cell)
            out_row.append(index[cell])
        rows.append(out_row)
    return np.array(rows, dtype=np.int64)


def to_skfuzzy(system: FuzzySystem, input_points: int = 601):
    """Build the equivalent scikit-fuzzy ``ControlSystem`` (reference for tests).

    scikit-fuzzy (with networkx) is a test dependency only; it is imported here,
    lazily. The sets are sampled with scikit-fuzzy's own ``trimf`` / ``gaussmf``, so
    the reference shares only the set parameters with the engine.

    Parameters
    ----------
    system : FuzzySystem
        The system to translate.
    input_points : int, optional
        Points of each input universe; choose it so that triangle vertices are grid
        points (601 does for Tables 1 and 2), where scikit-fuzzy's interpolation of
        the sampled sets equals the closed form the engine uses.

    Returns
    -------
    skfuzzy.control.ControlSystem
        Antecedents ``"e"``, ``"e_dot"`` and consequent ``"out"``, centroid
        defuzzification, the same output grid (``system.out_grid``).
    """
    import skfuzzy
    from skfuzzy import control as ctrl

    def variable(cls, fv: FuzzyVariable, x: np.ndarray, label: str):
        var = cls(x, label)
        for s in fv.sets:
            if s.shape == "tri":
                var[s.name] = skfuzzy.trimf(x, list(s.params))
            else:
                var[s.name] = skfuzzy.gaussmf(x, *s.params)
        return var

    e = variable(ctrl.Antecedent, system.e, np.linspace(*system.e.universe, input_points), "e")
    de = variable(
        ctrl.Antecedent, system.e_dot, np.linspace(*system.e_dot.universe, input_points), "e_dot"
    )
    out = variable(ctrl.Consequent, system.out, system.out_grid, "out")
    out.defuzzify_method = "centroid"
    rules = [
        ctrl.Rule(
            e[system.e.sets[i].name] & de[system.e_dot.sets[j].name], out[system.out.sets[k].name]
        )
        for i, row in enumerate(system.rules)
        for j, k in enumerate(row)
        if k >= 0
    ]
    return ctrl.ControlSystem(rules)
