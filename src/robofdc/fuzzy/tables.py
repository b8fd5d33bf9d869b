"""Fuzzy rule tables as data: variables, sets and rules, separate from evaluation.

A :class:`FuzzySystem` plays the part of scikit-fuzzy's ``ControlSystem``: it holds
the definition of a two-input (error ``e``, change of error ``e_dot``), one-output
Mamdani system and validates it at construction. :meth:`FuzzySystem.compiled` turns
it into the arrays that :mod:`robofdc.fuzzy.engine` evaluates (the part of
``ControlSystemSimulation``); the system itself holds no evaluation state.

The paper's two tables [1]_ are built by :func:`table1_anhvso` (Table 1, online tuning
of the ANHVSO gains ``mu3``, ``mu7``, Eq. 18-21) and :func:`table2_pd` (Table 2, PD
fuzzy part of the FBVSC, Eq. 55). The tables are kept twice: as printed in the paper
(``TABLE1_PRINTED``, ``TABLE2_PRINTED``, strings) and as read here (``TABLE1_RULES``,
``TABLE2_RULES``); see those constants for the reading.

References
----------
.. [1] F. Piltan, A. E. Prosvirin, M. Sohaib, B. Saldivar, J.-M. Kim, "An SVM-based
   neural adaptive variable structure observer for fault diagnosis and fault-tolerant
   control of a robot manipulator", Applied Sciences 10(4):1344, 2020.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from robofdc.errors import bad
from robofdc.fuzzy.engine import SHAPE_CODES, CompiledFuzzy, sample_membership

__all__ = [
    "SEVEN_LABELS",
    "TABLE1_OUT_CENTRES",
    "TABLE1_OUT_SIGMA",
    "TABLE1_OUT_LABELS",
    "TABLE1_PRINTED",
    "TABLE1_RULES",
    "TABLE2_PRINTED",
    "TABLE2_PRINTED_HEADERS",
    "TABLE2_RULES",
    "FuzzySet",
    "FuzzySystem",
    "FuzzyVariable",
    "rules_from_labels",
    "table1_anhvso",
    "table2_pd",
    "to_skfuzzy",
    "triangle_partition",
]

#: The seven linguistic values of every input of Tables 1 and 2, index -3..3 from
#: negative high to positive high.
SEVEN_LABELS = ("NeH", "NeM", "NeL", "Ze", "PoL", "PoM", "PoH")

#: Output values of Table 1: positive small, medium, big.
TABLE1_OUT_LABELS = ("PoS", "PoM", "PoB")

# Table 1 as printed, rows = error e (NeH..PoH), columns = change of error (NeH..PoH).
# Many "PoB" cells (and the last header "PoH") are typeset with the Cyrillic letters
# Er, o, Ve / En ("\u0420\u043e\u0412", "\u0420\u043e\u041d"); they are kept here as
# printed and read as their Latin look-alikes.
_B = "\u0420\u043e\u0412"  # Cyrillic "PoB" as printed
#: Table 1 of [1] as printed (7 x 7 strings, Cyrillic look-alike letters kept).
TABLE1_PRINTED = (
    (_B, _B, _B, "PoB", _B, "PoM", "PoS"),
    (_B, _B, "PoB", "PoB", "PoM", "PoM", "PoS"),
    (_B, "PoB", "PoB", "PoM", "PoM", "PoM", "PoS"),
    (_B, "PoB", "PoM", "PoM", "PoM", "PoS", "PoS"),
    (_B, "PoM", "PoM", "PoM", "PoM", "PoS", "PoS"),
    ("PoM", "PoM", "PoM", "PoM", "PoS", "PoS", "PoS"),
    ("PoM", "PoM", "PoM", "PoS", "PoS", "PoS", "PoS"),
)
del _B

_HOMOGLYPHS = str.maketrans({"\u0420": "P", "\u043e": "o", "\u0412": "B", "\u041d": "H"})

#: Table 1 as read: the printed table with Cyrillic look-alikes made Latin. Rows =
#: error e, columns = change of error, both in :data:`SEVEN_LABELS` order.
TABLE1_RULES = tuple(tuple(c.translate(_HOMOGLYPHS) for c in row) for row in TABLE1_PRINTED)

#: Row and column headers of Table 2 as printed: the last three are in the order
#: PoH, PoM, PoL.
TABLE2_PRINTED_HEADERS = ("NeH", "NeM", "NeL", "Ze", "PoH", "PoM", "PoL")

#: Table 2 of [1] as printed (7 x 7 strings, rows = error e, columns = its
#: derivative, both in :data:`TABLE2_PRINTED_HEADERS` order; "PeL" as printed).
TABLE2_PRINTED = (
    ("PoH", "PoH", "PoH", "PoH", "PoM", "PoL", "Ze"),
    ("PoH", "PoH", "PoH", "PoM", "PoL", "Ze", "NeL"),
    ("PoH", "PoH", "PoM", "PoL", "Ze", "PeL", "NeM"),
    ("PoH", "PoM", "PoL", "Ze", "NeL", "NeM", "NeH"),
    ("PoM", "PoL", "Ze", "NeL", "NeM", "NeH", "NeH"),
    ("PoL", "Ze", "NeL", "NeM", "NeH", "NeH", "NeH"),
    ("Ze", "NeL", "NeM", "NeH", "NeH", "NeH", "NeH"),
)

#: Table 2 as read: the printed cells with the headers taken in the order
#: NeH..Ze, PoL, PoM, PoH (the printed PoH/PoL swap is a typesetting slip: taken
#: literally the table would not be monotone) and "PeL" read as NeL. The result is
#: the usual diagonal PD rule base ``out = sat(-(i + j))`` over indices -3..3.
TABLE2_RULES = tuple(tuple("NeL" if c == "PeL" else c for c in row) for row in TABLE2_PRINTED)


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


#: Centres of the Table 1 output sets PoS, PoM, PoB: both universe edges and the
#: midpoint.
TABLE1_OUT_CENTRES = (0.15, 1.575, 3.0)
#: Standard deviation of the Table 1 output sets: full width at half maximum equal to
#: the centre spacing 1.425, so adjacent sets cross at 0.5 like the input triangles.
TABLE1_OUT_SIGMA = 1.425 / (2.0 * math.sqrt(2.0 * math.log(2.0)))


def table1_anhvso(n_points: int = 1001) -> FuzzySystem:
    """Table 1 of [1]: Mamdani tuning of the ANHVSO gains (Eq. 18-21).

    ``Upsilon = F(e, e_dot)`` scales the observer gains, ``mu3_new = mu3 * Upsilon``,
    ``mu7_new = mu7 * Upsilon`` (Eq. 18); large when the error and its change are
    negative, small when both are positive, as printed.

    * ``e`` in [-0.6, 0.6], ``e_dot`` in [-1.5, 1.5] (the scaled observer error and its
      rate; the caller supplies the scaling gains into these universes): 7 evenly
      spaced triangles each (:func:`triangle_partition`), NeH..PoH.
    * ``Upsilon`` in [0.15, 3] (dimensionless): Gaussians PoS, PoM, PoB centred at
      0.15, 1.575, 3 with ``sigma = 1.425 / (2 sqrt(2 ln 2)) = 0.6051``
      (adjacent sets cross at 0.5). The edge sets are half Gaussians inside the
      universe, so the centroid stays inside [0.633, 2.517] (measured, 1001 points).
    * Rules: :data:`TABLE1_RULES` (rows e, columns e_dot). At ``e = e_dot = 0`` only
      (Ze, Ze) -> PoM fires and ``Upsilon = 1.575``: at rest the tuned gains are
      1.575 times the nominal ``mu3``, ``mu7``, not equal to them.

    Parameters
    ----------
    n_points : int, optional
        Points of the output grid.

    Returns
    -------
    FuzzySystem
    """
    out = FuzzyVariable(
        "Upsilon",
        (0.15, 3.0),
        tuple(
            FuzzySet(n, "gauss", (c, TABLE1_OUT_SIGMA))
            for n, c in zip(TABLE1_OUT_LABELS, TABLE1_OUT_CENTRES)
        ),
        unit="1",
    )
    return FuzzySystem(
        e=FuzzyVariable(
            "e", (-0.6, 0.6), triangle_partition((-0.6, 0.6), SEVEN_LABELS), unit="scaled error"
        ),
        e_dot=FuzzyVariable(
            "e_dot",
            (-1.5, 1.5),
            triangle_partition((-1.5, 1.5), SEVEN_LABELS),
            unit="scaled error rate",
        ),
        out=out,
        rules=rules_from_labels(TABLE1_RULES, TABLE1_OUT_LABELS),
        n_points=n_points,
        name="table1_anhvso",
    )


def table2_pd(n_points: int = 1001) -> FuzzySystem:
    """Table 2 of [1]: PD fuzzy part of the FBVSC (Eq. 55), ``U_PD = F(e, e_dot)``.

    * ``e`` in [-0.3, 0.3] rad, ``e_dot`` in [-1.8, 1.8] rad/s: 7 evenly spaced
      triangles each, NeH..PoH.
    * ``u`` in [-18, 18] N*m: 7 evenly spaced triangles, peaks every 6 N*m; the
      centroid stays inside [-16, 16] N*m (the centroid of the half triangle PoH)
      because the edge sets are half triangles.
    * Rules: :data:`TABLE2_RULES`, i.e. ``out = sat(-(i + j))`` with indices -3..3:
      positive error gives negative torque, a stabilising PD action for
      ``e = q - q_ref``; with ``e = q_ref - q`` negate the output.
    * The surface is odd, ``u(-e, -e_dot) = -u(e, e_dot)``, but not monotone: where
      two rules with the same consequent fire, max-accumulation clips it at
      ``max(t, 1 - t)``, a ripple of up to 0.33 N*m along the saturated edges.

    Parameters
    ----------
    n_points : int, optional
        Points of the output grid.

    Returns
    -------
    FuzzySystem
    """
    return FuzzySystem(
        e=FuzzyVariable(
            "e", (-0.3, 0.3), triangle_partition((-0.3, 0.3), SEVEN_LABELS), unit="rad"
        ),
        e_dot=FuzzyVariable(
            "e_dot", (-1.8, 1.8), triangle_partition((-1.8, 1.8), SEVEN_LABELS), unit="rad/s"
        ),
        out=FuzzyVariable(
            "u", (-18.0, 18.0), triangle_partition((-18.0, 18.0), SEVEN_LABELS), unit="N*m"
        ),
        rules=rules_from_labels(TABLE2_RULES, SEVEN_LABELS),
        n_points=n_points,
        name="table2_pd",
    )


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
