"""VSO: the first-order variable-structure (sliding-mode) observer (paper Eq. 8-9).

Continuous form, on the nominal model (``e = y - x1_hat``)::

    x1' = x2 + mu1 sgn(e)
    x2' = M^-1 (tau + friction - C x2 - g) + M^-1 Theta + mu2 sgn(e)
    Theta = mu3 sgn(e)                                           (Eq. 9)

(Slotine, Hedrick & Misawa 1987; Canudas de Wit & Slotine 1991). The fault estimate is
the equivalent output injection. Discretised with the implicit sign (Acary &
Brogliato 2010), which gives ``s = sat(w / (mu1 dt))``: no numerical chattering, but
in its linear zone the injection is a one-step (deadbeat) differentiator of the
measurement, so the VSO's fault estimate amplifies noise by ``mu3 / (mu1 dt)`` -- the
high-frequency oscillation of the paper's Fig. 3, here a property of the observer,
not of the integration.
"""

from __future__ import annotations

from dataclasses import dataclass

from robofdc.observers.base import KIND_FIRST_ORDER, SlidingObserver

__all__ = ["VSO"]


@dataclass(frozen=True, eq=False)
class VSO(SlidingObserver):
    """First-order sliding-mode observer (Eq. 8-9); see the module docstring.

    Parameters
    ----------
    nominal : RobotModel
        Nominal model.
    gains : ObserverGains
        Uses ``vso_mu1`` (rad/s), ``vso_mu2`` (rad/s^2), ``vso_mu3`` (N*m), ``psi``.
    network : None
        Ignored.
    """

    name: str = "VSO"
    _kind = KIND_FIRST_ORDER

    def _injection_gains(self):
        g = self.gains
        return g.vso_mu1, g.vso_mu2, g.vso_mu3, 0.0
