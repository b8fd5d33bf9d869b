"""NHVSO: the HVSO plus the torque network (paper Eq. 13-17).

The HVSO of :mod:`robofdc.observers.hvso` whose model drift is
``M^-1 (tau + tau_nn(x1, x2) + friction - C x2 - g)``, with ``tau_nn`` the trained
three-layer network of Eq. 15 (:class:`~robofdc.observers.network.TorqueNetwork`)
supplying the model torque the nominal model gets wrong. The network also enters the
momentum (torque-residual) channel, so both residuals lose the model error. Because
the network removes most of the model error the disturbance to follow is smaller; the
NHVSO uses its own bound ``nhvso_lipschitz``.
"""

from __future__ import annotations

from dataclasses import dataclass

from robofdc.observers.hvso import HVSO

__all__ = ["NHVSO"]


@dataclass(frozen=True, eq=False)
class NHVSO(HVSO):
    """Neural higher-order sliding-mode observer (Eq. 16-17).

    Parameters
    ----------
    nominal : RobotModel
        Nominal model.
    gains : ObserverGains
        Uses ``nhvso_lipschitz`` (rad/s^3), ``lambda1..3``, ``psi``.
    network : TorqueNetwork or None
        The trained network; without one the observer is an HVSO with
        ``nhvso_lipschitz``.
    """

    name: str = "NHVSO"
    _uses_network = True

    def _lipschitz(self) -> float:
        return self.gains.nhvso_lipschitz
