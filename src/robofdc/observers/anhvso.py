"""ANHVSO: the NHVSO with fuzzy-adaptive fault-channel gains (paper Eq. 18-21, Table 1).

At every tick and joint the Mamdani system of Table 1
(:func:`robofdc.fuzzy.table1_anhvso`) maps the scaled position residual
``fuzzy_e_scale * e`` (universe [-0.6, 0.6]) and its scaled rate
``fuzzy_e_dot_scale * (e_k - e_{k-1}) / dt`` (universe [-1.5, 1.5]) to
``Upsilon in [0.15, 3]``, which scales the two fault-channel gains (Eq. 18)::

    mu3_new = mu3 * Upsilon,   mu7_new = mu7 * Upsilon

and the fault estimate is Eq. 21 (Eq. 12 with the new gains). Table 1 is used as
printed (its asymmetry in the sign of ``e`` included).
"""

from __future__ import annotations

from dataclasses import dataclass

from robofdc.observers.nhvso import NHVSO

__all__ = ["ANHVSO"]


@dataclass(frozen=True, eq=False)
class ANHVSO(NHVSO):
    """Adaptive neural higher-order sliding-mode observer (Eq. 18-21).

    Parameters
    ----------
    nominal : RobotModel
        Nominal model.
    gains : ObserverGains
        As :class:`~robofdc.observers.nhvso.NHVSO`, plus ``fuzzy_e_scale`` (1/rad) and
        ``fuzzy_e_dot_scale`` (s/rad).
    network : TorqueNetwork or None
        The trained network.
    """

    name: str = "ANHVSO"
    _uses_fuzzy = True
