"""AMFBVSC: MFBVSC with the switching gains tuned online by a fuzzy system
(paper Eq. 57-58).

``mu1(adaptive) = mu1 d_f``, ``mu2(adaptive) = mu2 d_f`` (Eq. 58) with
``d_f = F(e / e_scale, e_dot / e_dot_scale)`` from the PD-like fuzzy system of
:func:`robofdc.control.bvsc.adaptive_fuzzy` (the paper gives no table for it): the
factor is smallest at the sliding surface, where a switching gain only causes
chattering, and largest far from it, where it speeds convergence. Everything else is
:class:`~robofdc.control.mfbvsc.MFBVSC`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from robofdc.control.gains import AdaptiveGains
from robofdc.control.mfbvsc import MFBVSC
from robofdc.errors import bad


@dataclass(frozen=True)
class AMFBVSC(MFBVSC):
    """Adaptive modern fuzzy backstepping variable-structure controller (Eq. 57-58).

    Parameters
    ----------
    model : RobotModel
        Nominal model.
    gains : BacksteppingGains
    fuzzy : FuzzyPIDGains
    observer : ObserverFeedbackGains
    adaptive : AdaptiveGains
        Scaling of the fuzzy tuning inputs and range of ``d_f``.
    """

    name: str = "AMFBVSC"
    adaptive: AdaptiveGains = field(default_factory=AdaptiveGains)

    _adaptive = True

    def __post_init__(self) -> None:
        if not isinstance(self.adaptive, AdaptiveGains):
            raise bad("adaptive", "an AdaptiveGains", type(self.adaptive).__name__)
        super().__post_init__()
