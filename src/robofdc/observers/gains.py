"""Observer gains (paper Eq. 2-21): frozen, documented, validated parameter dataclasses.

Every gain is a named parameter with a unit and a source; none is a literal in the
observer code. The defaults are chosen on physical grounds (PUMA 560 friction, encoder
noise, 1 kHz sampling), not fitted to any benchmark result; ``docs/method.md`` gives
the reasoning.

Sections (``CONFIG_SECTIONS`` in :mod:`robofdc.observers`):

* ``[observers]`` -> :class:`ObserverGains`, which nests nothing: all fields are flat
  so that a TOML table sets them directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robofdc.params import check_real, param, set_field

__all__ = ["ObserverGains"]


def _pos(name: str, value: object, *, allow_zero: bool = False, high: float = 1e9) -> float:
    return check_real(name, value, low=0.0, low_open=not allow_zero, high=high)


@dataclass(frozen=True)
class ObserverGains:
    """Gains of the four observers and of their shared torque-residual channel.

    VSO (Eq. 8-9), first-order sliding-mode observer::

        x1' = x2 + mu1 sgn(e)
        x2' = a_nom(x1, x2, tau) + M^-1 Theta + mu2 sgn(e),   Theta = mu3 sgn(e)

    HVSO / NHVSO / ANHVSO (Eq. 10-21), Levant's second-order robust exact
    differentiator written around the nominal model (non-recursive form, Levant 2003;
    model-based as in Davila, Fridman & Levant 2005)::

        x1' = x2 + mu1 |e|^(2/3) sgn(e),           mu1 = lambda_1 L^(1/3)
        x2' = a_nom + Delta + mu7 |e|^(1/3) sgn(e),  mu7 = lambda_2 L^(2/3)
        Delta' = mu3 sgn(e),                       mu3 = lambda_3 L
        Theta = M_nom(x1) Delta

    with ``L`` the bound on the rate of change of the lumped disturbance acceleration
    the observer must follow (rad/s^3). ANHVSO multiplies ``mu3`` and ``mu7`` by the
    fuzzy output ``Upsilon`` (Eq. 18).

    Attributes are documented field by field (unit, meaning, source).
    """

    # --- VSO (Eq. 8-9) ------------------------------------------------------------
    vso_mu1: float = param(
        0.5, "rad/s",
        "VSO position injection; must exceed the velocity-estimate error for sliding "
        "(Canudas de Wit & Slotine 1991); 0.5 rad/s is about half the peak joint speed")
    vso_mu2: float = param(
        0.0, "rad/s^2",
        "VSO velocity injection (Eq. 8); 0 puts the whole equivalent injection into Theta "
        "(Eq. 9) so that the fault estimate is unbiased")
    vso_mu3: float = param(
        50.0, "N*m",
        "VSO fault-estimate gain (Eq. 9); must exceed the lumped disturbance torque "
        "(unmodelled Coulomb friction is 25-27 N*m on joint 1)")

    # --- HVSO family (Eq. 10-21) ----------------------------------------------------
    hvso_lipschitz: float = param(
        100.0, "rad/s^3",
        "L: bound on the rate of change of the lumped disturbance acceleration "
        "(friction/inertia ~ 10 rad/s^2 varying on the 0.1 s scale of the reference)")
    nhvso_lipschitz: float = param(
        30.0, "rad/s^3",
        "L for NHVSO/ANHVSO: the network removes most of the model error, leaving the "
        "fault and the network's residual error to follow")
    lambda1: float = param(2.0, "-", "Levant (2003) non-recursive gain of |e|^(2/3) (x1 equation)")
    lambda2: float = param(2.12, "-", "Levant (2003) non-recursive gain of |e|^(1/3) (x2 equation)")
    lambda3: float = param(1.1, "-", "Levant (2003) gain of the integral sgn(e) term (Delta)")

    boundary_layer: float = param(
        2e-6, "rad",
        "width of the boundary layer of the integral sgn(e) term (Delta) of the HVSO "
        "family: inside it the sign is sat(e / width); 0 gives the set-valued implicit "
        "sign. 2e-6 rad is above the O(dt^2) innovation of the noise-free sampled loop "
        "(which otherwise sustains a numerical limit cycle of +-1.5 N*m in Theta) and "
        "an eighth of the 1.7e-5 rad encoder noise std, so accuracy under noise is kept")

    # --- ANHVSO fuzzy adaptation (Eq. 18-21, Table 1) -----------------------------
    fuzzy_e_scale: float = param(
        2000.0, "1/rad",
        "scaling of the position residual into Table 1's e universe [-0.6, 0.6]: "
        "the edge 0.6 is 3e-4 rad, about 17 std of the 0.001 deg encoder noise and "
        "the size of the 0.015 deg sensor fault")
    fuzzy_e_dot_scale: float = param(
        10.0, "s/rad",
        "scaling of the residual's rate into Table 1's e_dot universe [-1.5, 1.5]: "
        "the edge 1.5 is 0.15 rad/s")

    # --- torque residual (Eq. 2-6, generalized momentum, De Luca & Mattone 2003) ----
    psi: float = param(
        10.0, "rad/s",
        "cut-off of the filtered-torque / momentum residual (Eq. 2: psi); 10 rad/s "
        "averages the 0.01 N*m torque noise and the velocity-estimate noise")
    residual_cutoff: float = param(
        0.0, "rad/s",
        "second pole of the reported torque residual, psi/(s+psi) * wc/(s+wc): the "
        "momentum residual passes the velocity-estimate noise (psi M x2_hat) at full "
        "gain, 3 psi (30) removes most of it for a 1/(3 psi) delay, which costs more "
        "accuracy than the noise (docs/diagnosis.md). 0: the first-order residual of "
        "Eq. 2-6")

    rest_hold_speed: float = param(
        0.02, "rad/s",
        "stick-aware momentum residual: while a joint's velocity estimate is below this "
        "speed its friction is whatever holds it (unknown within +-breakaway), so its "
        "residual is held and the momentum integral restarted from it (De Luca & Mattone's "
        "residual assumes a known friction). 0.02 rad/s is the speed below which the "
        "network and the identification do not trust a sample either (9 std of HVSO's "
        "velocity-estimate noise). 0: never held (the paper's residual)")

    def __post_init__(self) -> None:
        set_field(self, "vso_mu1", _pos("vso_mu1", self.vso_mu1))
        set_field(self, "vso_mu2", _pos("vso_mu2", self.vso_mu2, allow_zero=True))
        set_field(self, "vso_mu3", _pos("vso_mu3", self.vso_mu3))
        set_field(self, "hvso_lipschitz", _pos("hvso_lipschitz", self.hvso_lipschitz))
        set_field(self, "nhvso_lipschitz", _pos("nhvso_lipschitz", self.nhvso_lipschitz))
        for name in ("lambda1", "lambda2", "lambda3"):
            set_field(self, name, _pos(name, getattr(self, name), high=1e3))
        set_field(self, "fuzzy_e_scale", _pos("fuzzy_e_scale", self.fuzzy_e_scale))
        set_field(self, "fuzzy_e_dot_scale", _pos("fuzzy_e_dot_scale", self.fuzzy_e_dot_scale))
        set_field(self, "psi", _pos("psi", self.psi, high=1e5))
        set_field(self, "residual_cutoff", _pos("residual_cutoff", self.residual_cutoff,
                                                allow_zero=True, high=1e5))
        set_field(self, "rest_hold_speed", _pos("rest_hold_speed", self.rest_hold_speed,
                                                allow_zero=True, high=1e3))
        set_field(self, "boundary_layer", _pos("boundary_layer", self.boundary_layer,
                                               allow_zero=True, high=1.0))

    def hosm_gains(self, lipschitz: float) -> tuple[float, float, float]:
        """``(mu1, mu7, mu3)`` of the HVSO family for a Lipschitz bound ``L`` (rad/s^3).

        ``mu1 = lambda1 L^(1/3)`` (rad^(1/3)/s), ``mu7 = lambda2 L^(2/3)``
        (rad^(1/3)/s^2), ``mu3 = lambda3 L`` (rad/s^3).
        """
        return (self.lambda1 * lipschitz ** (1.0 / 3.0),
                self.lambda2 * lipschitz ** (2.0 / 3.0),
                self.lambda3 * lipschitz)

    def check_step(self, dt: float) -> None:
        """Refuse a sample period for which the discrete momentum filter is unstable."""
        from robofdc.errors import bad
        if not (math.isfinite(dt) and dt > 0):
            raise bad("dt", "a positive finite sample period in s", dt)
        if self.psi * dt >= 1.0:
            raise bad("observers.psi", f"psi * dt < 1 (dt = {dt:g} s)", self.psi)
