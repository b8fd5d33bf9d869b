"""MFBVSC: FBVSC plus the ANHVSO fault estimate and observer feedback (paper Eq. 56).

``U_MFBVSC = U_VSC + U_B + U_PID-fuzzy + U_O``. Here the observer enters three ways:

* fault compensation: ``tau -= LPF(Theta_hat)`` (the ``alpha^-1 Theta_hat_ANHVSO``
  term of Eq. 56, in torque units; ``Theta_hat + tau_nn`` with the observer's torque
  network), first-order low-pass at ``fault_cutoff_hz``; optionally frozen for
  ``jump_hold_s`` after a detected sensor jump;
* observer feedback ``U_O``: the surfaces use the observer's velocity ``x2_hat``
  instead of the differentiated measurement;
* sensor offset: a sensor fault is a step of ``y`` that no motion explains. The
  one-step innovation ``y_k - y_{k-1} - dt v_{k-1}`` is noise-sized (about
  ``sqrt(2)`` times the position-noise std) except at such a step; above
  ``jump_threshold_rad`` it is added to the offset estimate, which is subtracted from
  ``y``. After the onset a constant offset is unobservable from ``y`` and ``tau``
  (the observer tracks ``q + b``; only ``dg/dq b``, about 0.01 N*m, betrays it), so
  this onset jump is the only information the loop has about it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from robofdc.control.fbvsc import FBVSC
from robofdc.control.gains import ObserverFeedbackGains
from robofdc.errors import bad


@dataclass(frozen=True)
class MFBVSC(FBVSC):
    """Modern fuzzy backstepping variable-structure controller (Eq. 56).

    Parameters
    ----------
    model : RobotModel
        Nominal model.
    gains : BacksteppingGains
    fuzzy : FuzzyPIDGains
    observer : ObserverFeedbackGains
        Use of the feedback observer's output (``est`` of ``step``, required).
    network : TorqueNetwork, optional
        The feedback ANHVSO's torque network: the compensated torque is
        ``Theta_hat + tau_nn(x1_hat, x2_hat)`` (see
        :func:`~robofdc.control.bvsc.lumped_disturbance`).
    """

    name: str = "MFBVSC"
    observer: ObserverFeedbackGains = field(default_factory=ObserverFeedbackGains)
    network: object = None

    _observer = True

    def __post_init__(self) -> None:
        if not isinstance(self.observer, ObserverFeedbackGains):
            raise bad("observer", "an ObserverFeedbackGains", type(self.observer).__name__)
        super().__post_init__()
