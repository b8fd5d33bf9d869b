"""State and fault observers of the paper (Sec. 3.1, Eq. 2-23) and the torque network.

* :class:`VSO` (Eq. 8-9), :class:`HVSO` (Eq. 10-12), :class:`NHVSO` (Eq. 13-17),
  :class:`ANHVSO` (Eq. 18-21): all implement :class:`robofdc.sim.Observer` and a
  compiled ``run(y, tau, dt)``; each reports a position residual (Eq. 22), a torque
  residual (the generalized-momentum filtered torque of Eq. 2-6) and a fault estimate.
* :class:`TorqueNetwork`, :func:`train_torque_network` (Eq. 13-15).
* :class:`ObserverGains`: every gain, with unit and source.
* :func:`observer_bank`: the four observers, keyed by name, in the paper's order.
"""

from __future__ import annotations

from robofdc.observers.anhvso import ANHVSO
from robofdc.observers.base import ObserverState, SlidingObserver
from robofdc.observers.gains import ObserverGains
from robofdc.observers.hvso import HVSO
from robofdc.observers.network import TorqueNetwork, train_torque_network
from robofdc.observers.nhvso import NHVSO
from robofdc.observers.vso import VSO

__all__ = ["ANHVSO", "CONFIG_SECTIONS", "HVSO", "NHVSO", "ObserverGains", "ObserverState",
           "SlidingObserver", "TorqueNetwork", "VSO", "observer_bank", "train_torque_network"]

#: Configuration sections provided by this package (registered by robofdc.config).
CONFIG_SECTIONS = {"observers": ObserverGains}


def observer_bank(nominal, network: TorqueNetwork | None = None,
                  gains: ObserverGains | None = None) -> dict:
    """The four observers on one nominal model, keyed "VSO", "HVSO", "NHVSO", "ANHVSO".

    Parameters
    ----------
    nominal : RobotModel
        Nominal model (never the plant).
    network : TorqueNetwork or None
        Trained torque network for NHVSO and ANHVSO (without one they run on the
        nominal model alone).
    gains : ObserverGains, optional
        Defaults to ``ObserverGains()``.

    Returns
    -------
    dict of str -> Observer
    """
    gains = ObserverGains() if gains is None else gains
    return {"VSO": VSO(nominal, gains),
            "HVSO": HVSO(nominal, gains),
            "NHVSO": NHVSO(nominal, gains, network),
            "ANHVSO": ANHVSO(nominal, gains, network)}
