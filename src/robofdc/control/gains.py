"""Gains of the fault-tolerant controllers (paper Sec. 3.3, Eq. 41-58) with units.

Each controller takes frozen parameter dataclasses, validated at construction (a
negative or non-finite gain raises a one-line :class:`~robofdc.errors.ConfigError`):

* :class:`VSCGains` -- Eq. 41, computed torque plus the switching pair
  ``mu1 sgn(e) + mu2 sgn(e_dot)``;
* :class:`BacksteppingGains` -- Eq. 42-54, integral sliding surface and backstepping;
* :class:`FuzzyPIDGains` -- Eq. 55, PD-fuzzy (Table 2) plus PI-fuzzy;
* :class:`ObserverFeedbackGains` -- Eq. 56, use of the ANHVSO outputs;
* :class:`AdaptiveGains` -- Eq. 57-58, fuzzy scaling of the switching gains (on the
  disturbance channel by default, or the printed ``mu1``, ``mu2`` of ``v3'``).

:class:`ControlSettings` is the flat ``[control]`` configuration section that builds
all of them (``robofdc config`` lists its keys).
"""

from __future__ import annotations

from dataclasses import dataclass

from robofdc.errors import bad
from robofdc.params import check_bool, check_choice, check_int, check_real, param, set_field


def _positive(obj, names, *, zero_ok=False, high=1e6):
    for name in names:
        set_field(obj, name, check_real(name, getattr(obj, name), low=0.0,
                                        low_open=not zero_ok, high=high))


@dataclass(frozen=True)
class VSCGains:
    """Gains of the VSC (Eq. 41).

    ``qdd_cmd = qdd_ref - kd e_dot - kp e - mu1 sgn(e) - mu2 sgn(e_dot)`` with
    ``kp = w^2``, ``kd = 2 w``; torque by the nominal inverse dynamics. The switching
    pair is the twisting algorithm (Levant 1993), finite-time for ``mu1 > mu2 > 0``.
    """

    bandwidth_rad_s: float = param(20.0, "rad/s", "double pole of the linear part (kp = w^2, kd = 2w)")
    mu1_rad_s2: float = param(1.0, "rad/s^2", "switching gain on sgn(e) (Eq. 41 mu1)")
    mu2_rad_s2: float = param(0.5, "rad/s^2", "switching gain on sgn(e_dot) (Eq. 41 mu2)")
    velocity_cutoff_hz: float = param(40.0, "Hz", "cut-off of the differentiated-position velocity filter")

    def __post_init__(self) -> None:
        _positive(self, ("bandwidth_rad_s", "velocity_cutoff_hz"))
        _positive(self, ("mu1_rad_s2", "mu2_rad_s2"), zero_ok=True)
        if self.mu2_rad_s2 > self.mu1_rad_s2:
            raise bad("mu2_rad_s2", f"a number <= mu1_rad_s2 = {self.mu1_rad_s2:g} (twisting "
                      "condition mu1 > mu2)", self.mu2_rad_s2)


@dataclass(frozen=True)
class BacksteppingGains:
    """Gains of the backstepping variable-structure part (Eq. 42-54).

    Surfaces ``S2 = k1 e + k2 e_dot``, ``S1 = int S2 dt``, ``S3 = dS2/dt``; virtual
    controls ``w1 = -zeta1 v1``, ``w2 = -zeta2 v2 - v1 - zeta1 S2``; the last step
    drives ``v3`` with ``-zeta3 v3 - mu1 sgn(v3) - mu2 sgn(v2)``.
    """

    k1_per_s: float = param(20.0, "1/s", "position weight of the sliding surface (Eq. 43 k1)")
    k2: float = param(1.0, "-", "velocity weight of the sliding surface (Eq. 43 k2)")
    zeta1_per_s: float = param(20.0, "1/s", "backstepping gain zeta1 (Eq. 48)")
    zeta2_per_s: float = param(20.0, "1/s", "backstepping gain zeta2 (Eq. 51)")
    zeta3_per_s: float = param(20.0, "1/s", "backstepping gain zeta3 (Eq. 54)")
    mu1_rad_s3: float = param(2.0, "rad/s^3", "switching gain on sgn(v3) (Eq. 54)")
    mu2_rad_s3: float = param(1.0, "rad/s^3", "switching gain on sgn(v2)")
    velocity_cutoff_hz: float = param(40.0, "Hz", "cut-off of the differentiated-position velocity filter")

    def __post_init__(self) -> None:
        _positive(self, ("k1_per_s", "k2", "zeta1_per_s", "zeta2_per_s", "zeta3_per_s",
                         "velocity_cutoff_hz"))
        _positive(self, ("mu1_rad_s3", "mu2_rad_s3"), zero_ok=True)
        if self.mu2_rad_s3 > self.mu1_rad_s3:
            raise bad("mu2_rad_s3", f"a number <= mu1_rad_s3 = {self.mu1_rad_s3:g} "
                      "(V3 decreases only if mu1 > mu2)", self.mu2_rad_s3)


@dataclass(frozen=True)
class FuzzyPIDGains:
    """PD-fuzzy plus PI-fuzzy (Eq. 55, Table 2).

    ``U_PD = u_gain * F(e_gain * e, e_dot_gain * e_dot)`` with Table 2's universes
    (rad, rad/s, N*m) and ``e = q - q_ref``; ``U_PI = pi_gain * int U_PD dt``,
    clamped to ``+-pi_limit_Nm`` (anti-windup).
    """

    e_gain: float = param(10.0, "-", "scaling of the position error into Table 2's e universe")
    e_dot_gain: float = param(1.0, "-", "scaling of the velocity error into Table 2's e_dot universe")
    u_gain: float = param(1.0, "-", "scaling of Table 2's output u (N*m)")
    pi_gain_per_s: float = param(1.0, "1/s", "weight of the PI-fuzzy integral of U_PD")
    pi_limit_Nm: float = param(30.0, "N*m", "clamp of the PI-fuzzy integral (anti-windup)")
    n_points: int = param(201, "-", "points of the output grid of the centroid")

    def __post_init__(self) -> None:
        _positive(self, ("e_gain", "e_dot_gain", "u_gain", "pi_limit_Nm"))
        _positive(self, ("pi_gain_per_s",), zero_ok=True)
        set_field(self, "n_points", check_int("n_points", self.n_points, low=11, high=100001))


@dataclass(frozen=True)
class ObserverFeedbackGains:
    """How the MFBVSC uses the observer (Eq. 56).

    The fault estimate ``Theta_hat`` is low-pass filtered and subtracted from the
    torque; the observer's velocity ``x2_hat`` replaces the differentiated position;
    a sensor offset is estimated from the jump it causes at its onset.
    """

    compensate_fault: bool = param(False, "-", "subtract the observer's fault estimate from the torque")
    fault_cutoff_hz: float = param(50.0, "Hz", "cut-off of the low-pass on Theta_hat")
    fault_highpass_hz: float = param(0.5, "Hz", "high-pass corner on Theta_hat (0: none); below "
                                     "it the surface integral rejects the disturbance")
    use_observer_velocity: bool = param(False, "-", "velocity from the observer (x2_hat), not from y")
    sensor_offset_estimation: bool = param(True, "-", "estimate a sensor offset from its onset jump")
    jump_threshold_rad: float = param(1.5e-4, "rad",
                                      "one-step innovation above which a jump is a sensor offset")
    jump_hold_s: float = param(0.0, "s", "after a detected sensor jump, the fault compensation "
                               "is frozen this long (the observer's re-convergence is no torque)")

    def __post_init__(self) -> None:
        for name in ("compensate_fault", "use_observer_velocity", "sensor_offset_estimation"):
            set_field(self, name, check_bool(name, getattr(self, name)))
        _positive(self, ("fault_cutoff_hz", "jump_threshold_rad"))
        _positive(self, ("fault_highpass_hz", "jump_hold_s"), zero_ok=True)
        if self.fault_highpass_hz >= self.fault_cutoff_hz:
            raise bad("fault_highpass_hz", f"a number < fault_cutoff_hz = {self.fault_cutoff_hz:g}",
                      self.fault_highpass_hz)


#: Readings of Eq. 57-58 (``[control] adaptation``).
ADAPTATIONS: tuple[str, ...] = ("disturbance", "printed")


@dataclass(frozen=True)
class AdaptiveGains:
    """Fuzzy online tuning of the switching gains (Eq. 57-58).

    ``d_f`` in ``[d_min, d_max]``: small near the surface (less chattering), large far
    from it. It scales

    * ``adaptation = "disturbance"`` (default): the switching acceleration
      ``-d_f mu sat(v2 / boundary)`` added to the commanded acceleration, i.e. Eq. 57's
      ``alpha [mu1(adaptive) sgn ...]`` term of ``U_VSC``, where the fault torque enters
      (``v2' = ... + k2 (d + r)``); ``d_f = F(v2 / (kv e_scale), v2' / (kv e_dot_scale))``
      on the sliding variable, ``kv = k1 + zeta1 k2``;
    * ``adaptation = "printed"``: ``d_f = F(e / e_scale, e_dot / e_dot_scale)`` scales
      the backstepping pair ``mu1 sgn(v3) + mu2 sgn(v2)`` of ``v3'``, which the
      disturbance does not enter (measured: within 3 % of the MFBVSC).
    """

    adaptation: str = param("disturbance", "-", "what d_f scales: disturbance (a switching "
                            "acceleration on v2, where the fault enters) | printed (mu1, mu2 "
                            "of v3')")
    mu_rad_s2: float = param(1.0, "rad/s^2", "switching acceleration on the disturbance "
                             "channel before the factor d_f (adaptation = disturbance)")
    boundary_rad_s: float = param(0.02, "rad/s", "boundary layer of sat(v2 / boundary): 5 std "
                                  "of v2's noise at 0.001 deg (adaptation = disturbance)")
    e_scale_rad: float = param(2e-3, "rad", "error at which the tuning input saturates")
    e_dot_scale_rad_s: float = param(2e-2, "rad/s", "error rate at which the tuning input saturates")
    d_min: float = param(0.2, "-", "smallest gain factor d_f")
    d_max: float = param(3.0, "-", "largest gain factor d_f")

    def __post_init__(self) -> None:
        set_field(self, "adaptation", check_choice("adaptation", self.adaptation, ADAPTATIONS))
        _positive(self, ("e_scale_rad", "e_dot_scale_rad_s", "d_min", "d_max",
                         "boundary_rad_s"))
        _positive(self, ("mu_rad_s2",), zero_ok=True)
        if self.d_max <= self.d_min:
            raise bad("d_max", f"a number > d_min = {self.d_min:g}", self.d_max)


@dataclass(frozen=True)
class ControlSettings:
    """The ``[control]`` section: every gain of VSC, BVSC, FBVSC, MFBVSC and AMFBVSC."""

    vsc_bandwidth_rad_s: float = param(20.0, "rad/s", "VSC linear double pole")
    vsc_mu1_rad_s2: float = param(1.0, "rad/s^2", "VSC switching gain on sgn(e)")
    vsc_mu2_rad_s2: float = param(0.5, "rad/s^2", "VSC switching gain on sgn(e_dot)")
    k1_per_s: float = param(20.0, "1/s", "surface position weight k1")
    k2: float = param(1.0, "-", "surface velocity weight k2")
    zeta1_per_s: float = param(20.0, "1/s", "backstepping zeta1")
    zeta2_per_s: float = param(20.0, "1/s", "backstepping zeta2")
    zeta3_per_s: float = param(20.0, "1/s", "backstepping zeta3")
    mu1_rad_s3: float = param(2.0, "rad/s^3", "backstepping switching gain on sgn(v3)")
    mu2_rad_s3: float = param(1.0, "rad/s^3", "backstepping switching gain on sgn(v2)")
    velocity_cutoff_hz: float = param(40.0, "Hz", "velocity filter cut-off (no observer)")
    fuzzy_e_gain: float = param(10.0, "-", "PD-fuzzy error scaling")
    fuzzy_e_dot_gain: float = param(1.0, "-", "PD-fuzzy error-rate scaling")
    fuzzy_u_gain: float = param(1.0, "-", "PD-fuzzy output scaling")
    fuzzy_pi_gain_per_s: float = param(1.0, "1/s", "PI-fuzzy integral weight")
    fuzzy_pi_limit_Nm: float = param(30.0, "N*m", "PI-fuzzy integral clamp")
    fuzzy_points: int = param(201, "-", "fuzzy output grid points")
    vsc_compensate_fault: bool = param(True, "-", "VSC subtracts the observer's fault estimate (Eq. 41)")
    compensate_fault: bool = param(False, "-", "MFBVSC/AMFBVSC subtract the observer's fault "
                                   "estimate (off: measured to hurt, docs/method-control.md)")
    fault_cutoff_hz: float = param(50.0, "Hz", "low-pass cut-off on the fault estimate")
    fault_highpass_hz: float = param(0.5, "Hz", "MFBVSC/AMFBVSC high-pass corner on the fault estimate")
    use_observer_velocity: bool = param(False, "-", "MFBVSC/AMFBVSC velocity from the observer")
    sensor_offset_estimation: bool = param(True, "-", "MFBVSC/AMFBVSC sensor-offset estimation")
    jump_threshold_rad: float = param(1.5e-4, "rad", "sensor-offset jump threshold")
    jump_hold_s: float = param(0.0, "s", "MFBVSC/AMFBVSC: fault compensation frozen this long "
                               "after a detected sensor jump")
    train_network: bool = param(False, "-", "control experiment: train the ANHVSO torque network on "
                                "fault-free runs of each controller that reads the observer "
                                "(seed = test seed + network_seed_offset); false: the given network")
    network_train_runs: int = param(2, "-", "fault-free training runs per controller (train_network)")
    network_seed_offset: int = param(1000, "-", "training seed minus test seed (>= 1: never the test noise)")
    adaptation: str = param("disturbance", "-", "AMFBVSC: d_f scales a switching acceleration "
                            "on the disturbance channel (disturbance) or the printed mu1, mu2 "
                            "of v3' (printed); docs/method-control.md")
    adapt_mu_rad_s2: float = param(1.0, "rad/s^2", "AMFBVSC switching acceleration (disturbance)")
    adapt_boundary_rad_s: float = param(0.02, "rad/s", "AMFBVSC boundary layer on v2 (disturbance)")
    adapt_e_scale_rad: float = param(2e-3, "rad", "AMFBVSC tuning error scale")
    adapt_e_dot_scale_rad_s: float = param(2e-2, "rad/s", "AMFBVSC tuning error-rate scale")
    adapt_d_min: float = param(0.2, "-", "AMFBVSC smallest gain factor")
    adapt_d_max: float = param(3.0, "-", "AMFBVSC largest gain factor")

    def __post_init__(self) -> None:
        set_field(self, "vsc_compensate_fault",
                  check_bool("vsc_compensate_fault", self.vsc_compensate_fault))
        set_field(self, "train_network", check_bool("train_network", self.train_network))
        set_field(self, "network_train_runs",
                  check_int("network_train_runs", self.network_train_runs, low=1, high=64))
        set_field(self, "network_seed_offset",
                  check_int("network_seed_offset", self.network_seed_offset, low=1))
        # build every part once so that a bad value fails here, named as in the file
        self.vsc(), self.backstepping(), self.fuzzy(), self.observer(), self.adaptive()

    def vsc(self) -> VSCGains:
        """The VSC gains (``vsc_*`` fields and ``velocity_cutoff_hz``)."""
        return _named(VSCGains, bandwidth_rad_s=self.vsc_bandwidth_rad_s,
                      mu1_rad_s2=self.vsc_mu1_rad_s2, mu2_rad_s2=self.vsc_mu2_rad_s2,
                      velocity_cutoff_hz=self.velocity_cutoff_hz)

    def backstepping(self) -> BacksteppingGains:
        """The backstepping gains of BVSC and its successors (``k*``, ``zeta*``, ``mu*``)."""
        return _named(BacksteppingGains, k1_per_s=self.k1_per_s, k2=self.k2,
                      zeta1_per_s=self.zeta1_per_s, zeta2_per_s=self.zeta2_per_s,
                      zeta3_per_s=self.zeta3_per_s, mu1_rad_s3=self.mu1_rad_s3,
                      mu2_rad_s3=self.mu2_rad_s3, velocity_cutoff_hz=self.velocity_cutoff_hz)

    def fuzzy(self) -> FuzzyPIDGains:
        """The fuzzy PID gains of FBVSC and its successors (``fuzzy_*`` fields)."""
        return _named(FuzzyPIDGains, e_gain=self.fuzzy_e_gain,
                      e_dot_gain=self.fuzzy_e_dot_gain, u_gain=self.fuzzy_u_gain,
                      pi_gain_per_s=self.fuzzy_pi_gain_per_s, pi_limit_Nm=self.fuzzy_pi_limit_Nm,
                      n_points=self.fuzzy_points)

    def observer(self) -> ObserverFeedbackGains:
        """How MFBVSC / AMFBVSC use the observer (fault compensation, velocity, jumps)."""
        return _named(ObserverFeedbackGains, compensate_fault=self.compensate_fault,
                      fault_cutoff_hz=self.fault_cutoff_hz,
                      fault_highpass_hz=self.fault_highpass_hz,
                      use_observer_velocity=self.use_observer_velocity,
                      sensor_offset_estimation=self.sensor_offset_estimation,
                      jump_threshold_rad=self.jump_threshold_rad,
                      jump_hold_s=self.jump_hold_s)

    def adaptive(self) -> AdaptiveGains:
        """The AMFBVSC gain adaptation (``adapt_*`` fields)."""
        return _named(AdaptiveGains, adaptation=self.adaptation, mu_rad_s2=self.adapt_mu_rad_s2,
                      boundary_rad_s=self.adapt_boundary_rad_s, e_scale_rad=self.adapt_e_scale_rad,
                      e_dot_scale_rad_s=self.adapt_e_dot_scale_rad_s, d_min=self.adapt_d_min,
                      d_max=self.adapt_d_max)


# field of a part -> field of ControlSettings, for error messages in the file's names
_PREFIX = {VSCGains: {"bandwidth_rad_s": "vsc_bandwidth_rad_s", "mu1_rad_s2": "vsc_mu1_rad_s2",
                      "mu2_rad_s2": "vsc_mu2_rad_s2"},
           FuzzyPIDGains: {"n_points": "fuzzy_points"},
           AdaptiveGains: {"adaptation": "adaptation"}, BacksteppingGains: {}, ObserverFeedbackGains: {}}
_PART_PREFIX = {FuzzyPIDGains: "fuzzy_", AdaptiveGains: "adapt_"}


def _named(cls, **kwargs):
    """Build a part, renaming the field in an error to its ControlSettings name."""
    from robofdc.errors import ConfigError
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        msg = str(exc)
        field_name = msg.split(":", 1)[0]
        new = _PREFIX[cls].get(field_name, _PART_PREFIX.get(cls, "") + field_name)
        raise ConfigError(new + msg[len(field_name):]) from None
