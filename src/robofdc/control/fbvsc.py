"""FBVSC: BVSC plus PD-fuzzy plus PI-fuzzy (paper Eq. 55, Table 2).

``U_FBVSC = U_BVSC + U_PD + U_PI`` with ``U_PD = u_gain F(e_gain e, e_dot_gain e_dot)``,
``F`` the Table 2 Mamdani system (:func:`robofdc.fuzzy.table2_pd`, read as the diagonal
rule base ``out = sat(-(i + j))``), ``e = q - q_ref`` (rad) and
``U_PI = pi_gain int U_PD dt`` (Eq. 55: "U_PI-fuzzy = int U_PD-fuzzy"; the PI-like
fuzzy built from the PD table, clamped for anti-windup). Both in N*m, added to the
nominal computed torque of :class:`~robofdc.control.bvsc.BVSC`. No observer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from robofdc.control.bvsc import BVSC
from robofdc.control.gains import FuzzyPIDGains
from robofdc.errors import bad


@dataclass(frozen=True)
class FBVSC(BVSC):
    """Fuzzy backstepping variable-structure controller (Eq. 55).

    Parameters
    ----------
    model : RobotModel
        Nominal model.
    gains : BacksteppingGains
        Backstepping part (Eq. 42-54).
    fuzzy : FuzzyPIDGains
        PD-fuzzy / PI-fuzzy scaling (Eq. 55).
    """

    name: str = "FBVSC"
    fuzzy: FuzzyPIDGains = field(default_factory=FuzzyPIDGains)

    _fuzzy = True

    def __post_init__(self) -> None:
        if not isinstance(self.fuzzy, FuzzyPIDGains):
            raise bad("fuzzy", "a FuzzyPIDGains", type(self.fuzzy).__name__)
        super().__post_init__()
