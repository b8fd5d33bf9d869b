"""AMFBVSC: MFBVSC with the switching gains tuned online by a fuzzy system
(paper Eq. 57-58).

Eq. 57 puts ``mu1(adaptive) = mu1 d_f``, ``mu2(adaptive) = mu2 d_f`` (Eq. 58) in the
switching term of ``U_VSC``, ``alpha [mu sgn(...)]``: a switching *acceleration* mapped
to torque through the inertia, i.e. where the fault torque enters the plant. Two
readings, ``[control] adaptation``:

* ``"disturbance"`` (default): ``r = -d_f mu sat(v2 / boundary)`` is added to the
  commanded acceleration (:func:`robofdc.control.bvsc.adaptive_switching`), with
  ``d_f = F(v2 / (kv e_scale), v2' / (kv e_dot_scale))`` on the sliding variable ``v2``
  (whose derivative the lumped disturbance enters) and its nominal rate,
  ``kv = k1 + zeta1 k2``;
* ``"printed"``: ``d_f = F(e / e_scale, e_dot / e_dot_scale)`` scales the backstepping
  pair ``mu1 sgn(v3) + mu2 sgn(v2)`` of ``v3'`` (the torque rate), which the disturbance
  does not enter: measured within 3 % of the MFBVSC.

``F`` is the PD-like system of :func:`robofdc.control.bvsc.adaptive_fuzzy` (the paper
gives no table for it): smallest at the sliding surface, where a switching gain only
causes chattering, largest far from it. Everything else is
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
        Reading (``adaptation``), switching acceleration and boundary layer, scaling of
        the fuzzy tuning inputs and range of ``d_f``.
    """

    name: str = "AMFBVSC"
    adaptive: AdaptiveGains = field(default_factory=AdaptiveGains)

    _adaptive = True

    def __post_init__(self) -> None:
        if not isinstance(self.adaptive, AdaptiveGains):
            raise bad("adaptive", "an AdaptiveGains", type(self.adaptive).__name__)
        super().__post_init__()
