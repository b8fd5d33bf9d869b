"""HVSO: the higher-order (super-twisting family) variable-structure observer (Eq. 10-12).

Levant's second-order robust exact differentiator (Levant 2003, non-recursive form)
written around the nominal model, as in the model-based super-twisting observer of
Davila, Fridman & Levant (2005), with ``e = y - x1_hat``::

    x1'    = x2 + mu1 |e|^(2/3) sgn(e)
    x2'    = M^-1 (tau + friction - C x2 - g) + Delta + mu7 |e|^(1/3) sgn(e)
    Delta' = mu3 sgn(e)
    Theta  = M Delta                                           (Eq. 12)

``Delta`` is the integral state of Eq. 10-11 that absorbs the lumped disturbance
(fault plus model error): once ``e`` slides, ``Delta`` equals the disturbance
acceleration, continuously, so ``Theta`` is a continuous fault estimate. Gains
``mu1 = 2 L^(1/3)``, ``mu7 = 2.12 L^(2/3)``, ``mu3 = 1.1 L``. The discontinuous term
is integrated and discretised implicitly (see :mod:`robofdc.observers.base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from robofdc.observers.base import KIND_HIGHER_ORDER, SlidingObserver

__all__ = ["HVSO"]


@dataclass(frozen=True, eq=False)
class HVSO(SlidingObserver):
    """Higher-order sliding-mode observer (Eq. 10-12) on the nominal model.

    Parameters
    ----------
    nominal : RobotModel
        Nominal model.
    gains : ObserverGains
        Uses ``hvso_lipschitz`` (rad/s^3), ``lambda1..3``, ``psi``.
    network : None
        Ignored.
    """

    name: str = "HVSO"
    _kind = KIND_HIGHER_ORDER

    def _lipschitz(self) -> float:
        return self.gains.hvso_lipschitz

    def _injection_gains(self):
        mu1, mu7, mu3 = self.gains.hosm_gains(self._lipschitz())
        return mu1, 0.0, mu3, mu7
