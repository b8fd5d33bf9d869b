"""The paper's fuzzy rule tables as data (Tables 1 and 2).

The two tables [1]_ are built by :func:`table1_anhvso` (Table 1, online tuning
of the ANHVSO gains ``mu3``, ``mu7``, Eq. 18-21) and :func:`table2_pd` (Table 2, PD
fuzzy part of the FBVSC, Eq. 55), as :class:`~robofdc.fuzzy.system.FuzzySystem`
objects (:mod:`robofdc.fuzzy.system`). The tables are kept twice: as printed in the paper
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

from robofdc.fuzzy.system import (FuzzySet, FuzzySystem, FuzzyVariable, rules_from_labels,
                                  triangle_partition)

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
    "table1_anhvso",
    "table2_pd",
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
