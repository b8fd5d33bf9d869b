"""BVSC: backstepping variable-structure control on an integral sliding surface
(paper Eq. 42-54), and the compiled kernel shared by FBVSC, MFBVSC and AMFBVSC.

Per joint, with the tracking error ``e = q - q_ref`` (rad)::

    S2 = k1 e + k2 e_dot                     (Eq. 43-44: the sliding variable)
    S1 = int S2 dt                           (Eq. 43: the integral surface)
    S3 = dS2/dt = k1 e_dot + k2 a            (Eq. 45; a = commanded e_ddot)

so that ``S1' = S2``, ``S2' = S3``, ``S3' = k1 a + k2 a'`` (Eq. 46, the third-order
system; the printed ``S2' = S1`` is read ``S2' = S3``). Backstepping (Eq. 47-54)::

    v1 = S1,        w1 = -zeta1 v1                          (Eq. 48)
    v2 = S2 - w1,   w2 = -zeta2 v2 - v1 - zeta1 S2          (Eq. 50-51)
    v3 = S3 - w2
    S3' chosen so that v3' = -zeta3 v3 - v2 - mu1 sgn(v3) - mu2 sgn(v2)

which gives ``V3 = (v1^2 + v2^2 + v3^2)/2`` and ``V3' = -zeta1 v1^2 - zeta2 v2^2 -
zeta3 v3^2 - mu1 |v3| - mu2 v3 sgn(v2) <= -sum zeta_i v_i^2 - (mu1 - mu2)|v3|``
(Eq. 54). The commanded acceleration ``a`` is a controller state integrated from
``a' = (S3' - k1 a) / k2``: the switching acts on the torque *rate*, so the torque is
continuous -- the reason the BVSC chatters less than the VSC. The torque is the
nominal inverse dynamics (the ``alpha, beta, gamma`` of Eq. 41-42)::

    tau = M_nom(q) (qdd_ref + a [+ r]) + C_nom(q, qd) qd + g_nom(q)  [+ U_fuzzy - Theta_hat]

with ``r`` the AMFBVSC's switching acceleration on the disturbance channel
(:func:`adaptive_switching`, ``[control] adaptation = "disturbance"``).

Position is the measurement ``y`` (minus the estimated sensor offset in MFBVSC /
AMFBVSC); velocity is ``y`` differentiated and low-pass filtered (first order), or the
observer's ``x2_hat`` in MFBVSC / AMFBVSC.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.control.gains import (AdaptiveGains, BacksteppingGains, FuzzyPIDGains,
                                   ObserverFeedbackGains)
from robofdc.errors import bad
from robofdc.fuzzy import table2_pd
from robofdc.fuzzy.engine import evaluate_into, fuzzy_scratch
# the observers' single-robot step (one kernel for VSO..ANHVSO), for RealTimeLoop
from robofdc.observers.base import advance_into
from robofdc.robots import RobotModel
from robofdc.sim.interfaces import CompiledController, ObserverOutput
from robofdc.sim.plant import use_parallel
from robofdc.trajectory import Reference

# indices into the gain vector ``g`` of the kernels
G_DT, G_K1, G_K2, G_Z1, G_Z2, G_Z3, G_MU1, G_MU2, G_ALPHA_V, G_E, G_DE, G_U, G_KI, \
    G_PILIM, G_ALPHA_TH, G_JUMP, G_AD_E, G_AD_DE, G_ALPHA_HP, G_HOLD, G_AD_MU, G_AD_PHI, \
    G_AD_VS, G_AD_VDS = range(24)
N_GAINS = 24
# indices into the flag vector; F_ADAPT: 0 none, 1 printed (mu1, mu2 of v3'),
# 2 disturbance (switching on the commanded acceleration, see adaptive_switching)
F_FUZZY, F_ADAPT, F_OBS_VEL, F_COMP, F_SENSOR = range(5)
N_FLAGS = 5
ADAPT_PRINTED, ADAPT_DISTURBANCE = 1, 2


class BVSCState(NamedTuple):
    """State of the backstepping family, each of shape (n_runs, n_joints).

    Attributes
    ----------
    y_prev : measured position at the previous tick, rad
    v_meas : differentiated, low-pass filtered (offset-corrected) measurement, rad/s
    v_hat : velocity used by the control law at the previous tick, rad/s
    s1 : integral sliding surface ``S1 = int (k1 e + k2 e_dot) dt``, rad
    a : commanded error acceleration (backstepping state), rad/s^2
    u_pi : PI-fuzzy integral ``pi_gain * int U_PD dt``, N*m
    theta_f : low-pass filtered fault estimate, N*m
    theta_s : its slow low-pass (the part the surface integral already rejects), N*m
    offset : estimated sensor offset, rad
    hold : ticks left during which the fault compensation is frozen (after a detected
        sensor jump, whose observer transient is not a torque), -
    """

    y_prev: np.ndarray
    v_meas: np.ndarray
    v_hat: np.ndarray
    s1: np.ndarray
    a: np.ndarray
    u_pi: np.ndarray
    theta_f: np.ndarray
    theta_s: np.ndarray
    offset: np.ndarray
    hold: np.ndarray


@nb.njit(cache=True, inline="always")
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@nb.njit(cache=True, inline="always")
def adaptive_switching(v2, df, mu, phi):
    """The AMFBVSC's switching acceleration on the disturbance channel, rad/s^2.

    ``r = -d_f mu sat(v2 / phi)``: added to the commanded acceleration (not to the
    backstepping state ``a``), it enters ``v2' = v3 - zeta2 v2 - v1 + k2 (d + r)``
    exactly where the lumped disturbance ``d = M^-1 (fault + model error)`` does, so
    that ``v2 k2 (d + r) <= -k2 (d_f mu - |d|) |v2|`` outside the boundary layer
    ``|v2| < phi`` (rad/s, sized from the measurement noise of ``v2``). ``d_f`` is the
    Eq. 58 factor on the sliding variable ``v2`` and its nominal rate.
    """
    s = v2 / phi
    return -df * mu * min(max(s, -1.0), 1.0)


@nb.njit(cache=True, nogil=True, _nrt=False)
def bvsc_core(p, fz_pd, fz_ad, y, x2, theta, qr, qdr, qddr,
              y_prev, v_meas, v_hat, s1, a, u_pi, theta_f, theta_s, offset, hold, g, flags,
              o_y_prev, o_vm, o_v, o_s1, o_a, o_upi, o_thf, o_ths, o_off, o_hold, tau,
              work, pd_f, pd_w, ad_f, ad_w):
    """One tick of the backstepping family for one robot (all arrays of shape (n,)).

    Parameters
    ----------
    p : DynamicsParams
        Nominal model.
    fz_pd, fz_ad : CompiledFuzzy
        Table 2 PD-fuzzy system (Eq. 55) and the gain-tuning system (Eq. 58); read
        only when the corresponding flag is set.
    y : measured position, rad
    x2 : observer velocity ``x2_hat``, rad/s (read if ``flags[F_OBS_VEL]``)
    theta : observer fault estimate, N*m (read if ``flags[F_COMP]``)
    qr, qdr, qddr : reference, rad, rad/s, rad/s^2
    y_prev .. offset : state in (see :class:`BVSCState`), in field order
    g : ndarray of shape (N_GAINS,), float64
        Gains, indexed by the ``G_*`` constants.
    flags : ndarray of shape (N_FLAGS,), int64
        Parts switched on, indexed by the ``F_*`` constants.
    o_y_prev .. o_off : state out, in field order (may alias the inputs)
    tau : torque out, N*m
    work : ndarray of shape (4, n)
        Scratch.
    pd_f, pd_w, ad_f, ad_w : ndarray
        Scratch of the two fuzzy systems (:func:`~robofdc.fuzzy.engine.fuzzy_scratch`);
        the caller allocates all scratch (the real-time tick once, up front).
    """
    n = y.shape[0]
    dt = g[G_DT]
    k1 = g[G_K1]
    k2 = g[G_K2]
    z1 = g[G_Z1]
    z2 = g[G_Z2]
    z3 = g[G_Z3]
    pos = work[0]
    vel = work[1]
    acc = work[2]
    extra = work[3]
    # a sensor jump on any joint: the observer re-converges onto the shifted
    # measurement and its fault estimate (M_nom Delta, coupled through M) carries a
    # transient that is no torque; the compensation is frozen for G_HOLD ticks
    jump = False
    if flags[F_SENSOR] != 0:
        for i in range(n):
            if abs(y[i] - y_prev[i] - dt * v_meas[i]) > g[G_JUMP]:
                jump = True
    for i in range(n):
        off = offset[i]
        if flags[F_SENSOR] != 0:
            # a sensor offset is a jump of y that the motion cannot explain
            # (predicted with the measurement's own velocity: the observer's may lag)
            innov = y[i] - y_prev[i] - dt * v_meas[i]
            if abs(innov) > g[G_JUMP]:
                off += innov
        yc = y[i] - off
        raw = (yc - (y_prev[i] - offset[i])) / dt
        vm = v_meas[i] + g[G_ALPHA_V] * (raw - v_meas[i])
        v = x2[i] if flags[F_OBS_VEL] != 0 else vm
        e = yc - qr[i]
        ed = v - qdr[i]
        S2 = k2 * ed + k1 * e
        S1 = s1[i] + dt * S2
        S3 = k1 * ed + k2 * a[i]
        mu1 = g[G_MU1]
        mu2 = g[G_MU2]
        if flags[F_ADAPT] == ADAPT_PRINTED:
            df = evaluate_into(fz_ad, e / g[G_AD_E], ed / g[G_AD_DE], ad_f, ad_w)
            mu1 *= df
            mu2 *= df
        v1 = S1
        v2 = S2 + z1 * S1
        v3 = S3 + z2 * v2 + v1 + z1 * S2
        dv1 = v2 - z1 * v1
        dv2 = v3 - z2 * v2 - v1
        dv3 = -z3 * v3 - v2 - mu1 * _sgn(v3) - mu2 * _sgn(v2)
        # v3' = S3' + zeta2 v2' + v1' + zeta1 S3
        dS3 = dv3 - z2 * dv2 - dv1 - z1 * S3
        an = a[i] + dt * (dS3 - k1 * a[i]) / k2
        uf = 0.0
        upi = u_pi[i]
        if flags[F_FUZZY] != 0:
            upd = g[G_U] * evaluate_into(fz_pd, g[G_E] * e, g[G_DE] * ed, pd_f, pd_w)
            upi = upi + dt * g[G_KI] * upd
            lim = g[G_PILIM]
            upi = min(max(upi, -lim), lim)
            uf = upd + upi
        thf = theta_f[i]
        ths = theta_s[i]
        hd = g[G_HOLD] if jump else hold[i]
        if flags[F_COMP] != 0:
            if hd > 0.0:
                hd -= 1.0
            else:
                thf = thf + g[G_ALPHA_TH] * (theta[i] - thf)
                ths = ths + g[G_ALPHA_HP] * (thf - ths)
            uf -= thf - ths
        pos[i] = yc
        vel[i] = v
        acc[i] = qddr[i] + an
        if flags[F_ADAPT] == ADAPT_DISTURBANCE:
            # where the fault torque enters: v2' = v3 - zeta2 v2 - v1 + k2 (d + r)
            dfd = evaluate_into(fz_ad, v2 / g[G_AD_VS], dv2 / g[G_AD_VDS], ad_f, ad_w)
            acc[i] += adaptive_switching(v2, dfd, g[G_AD_MU], g[G_AD_PHI])
        extra[i] = uf
        o_y_prev[i] = y[i]
        o_vm[i] = vm
        o_v[i] = v
        o_s1[i] = S1
        o_a[i] = an
        o_upi[i] = upi
        o_thf[i] = thf
        o_ths[i] = ths
        o_off[i] = off
        o_hold[i] = hd
    dyn.inverse_dynamics(p, pos, vel, acc, tau)
    for i in range(n):
        tau[i] += extra[i]


@nb.njit(cache=True, parallel=True)
def bvsc_batch(p, fz_pd, fz_ad, y, x2, theta, qr, qdr, qddr,
               y_prev, v_meas, v_hat, s1, a, u_pi, theta_f, theta_s, offset, hold, g, flags,
               o_y_prev, o_vm, o_v, o_s1, o_a, o_upi, o_thf, o_ths, o_off, o_hold, tau):
    """:func:`bvsc_core` for each row of (n_runs, n) arrays."""
    for r in nb.prange(y.shape[0]):
        work = np.empty((4, y.shape[1]))
        pd_f, pd_w = fuzzy_scratch(fz_pd)
        ad_f, ad_w = fuzzy_scratch(fz_ad)
        bvsc_core(p, fz_pd, fz_ad, y[r], x2[r], theta[r], qr[r], qdr[r], qddr[r],
                  y_prev[r], v_meas[r], v_hat[r], s1[r], a[r], u_pi[r], theta_f[r], theta_s[r],
                  offset[r], hold[r], g, flags, o_y_prev[r], o_vm[r], o_v[r], o_s1[r], o_a[r],
                  o_upi[r], o_thf[r], o_ths[r], o_off[r], o_hold[r], tau[r], work, pd_f, pd_w,
                  ad_f, ad_w)


@nb.njit(cache=True, nogil=True)
def bvsc_serial(p, fz_pd, fz_ad, y, x2, theta, qr, qdr, qddr,
                y_prev, v_meas, v_hat, s1, a, u_pi, theta_f, theta_s, offset, hold, g, flags,
                o_y_prev, o_vm, o_v, o_s1, o_a, o_upi, o_thf, o_ths, o_off, o_hold, tau):
    """:func:`bvsc_batch` in one thread, for small batches (``use_parallel``)."""
    work = np.empty((4, y.shape[1]))
    pd_f, pd_w = fuzzy_scratch(fz_pd)
    ad_f, ad_w = fuzzy_scratch(fz_ad)
    for r in range(y.shape[0]):
        bvsc_core(p, fz_pd, fz_ad, y[r], x2[r], theta[r], qr[r], qdr[r], qddr[r],
                  y_prev[r], v_meas[r], v_hat[r], s1[r], a[r], u_pi[r], theta_f[r], theta_s[r],
                  offset[r], hold[r], g, flags, o_y_prev[r], o_vm[r], o_v[r], o_s1[r], o_a[r],
                  o_upi[r], o_thf[r], o_ths[r], o_off[r], o_hold[r], tau[r], work, pd_f, pd_w,
                  ad_f, ad_w)


@nb.njit(cache=True, nogil=True)
def bvsc_tick(prm, s, r, y, est, qr, qdr, qddr, tau):
    """:meth:`BVSC.step` of run ``r``, in place: the hook of the compiled closed loop
    (:class:`~robofdc.sim.CompiledController`; ``prm`` from :meth:`BVSC.compiled_tick`)."""
    p, fz_pd, fz_ad, g, flags, observer, with_network = prm
    x2 = theta = y
    if observer:
        x2 = est[1]
        theta = est[2]
        if with_network:  # lumped_disturbance: Theta_hat + tau_nn
            theta = est[2] + est[5]
    work = np.empty((4, y.shape[0]))
    pd_f, pd_w = fuzzy_scratch(fz_pd)
    ad_f, ad_w = fuzzy_scratch(fz_ad)
    bvsc_core(p, fz_pd, fz_ad, y, x2, theta, qr, qdr, qddr, s[0][r], s[1][r], s[2][r], s[3][r],
              s[4][r], s[5][r], s[6][r], s[7][r], s[8][r], s[9][r], g, flags, s[0][r], s[1][r],
              s[2][r], s[3][r], s[4][r], s[5][r], s[6][r], s[7][r], s[8][r], s[9][r], tau, work,
              pd_f, pd_w, ad_f, ad_w)


def lumped_disturbance(est: ObserverOutput, network) -> np.ndarray:
    """The torque the nominal model misses, as the feedback observer estimates it, N*m.

    ``Theta_hat`` (``est.fault``) is what the observer's model -- nominal model plus
    torque network -- does not explain; with a network the compensated disturbance is
    ``Theta_hat + tau_nn`` (the network's friction and mass error exactly as the
    observer's last step added them, ``est.model_torque``). Without one it is
    ``Theta_hat``.
    """
    if network is None:
        return est.fault
    return est.fault + est.model_torque


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Coefficient of ``x += alpha (u - x)``, a first-order low-pass at ``cutoff_hz``."""
    tf = 1.0 / (2.0 * np.pi * cutoff_hz)
    return dt / (tf + dt)


def adaptive_fuzzy(gains: AdaptiveGains, n_points: int = 201):
    """The PD-like fuzzy system of Eq. 58 giving the gain factor ``d_f``.

    Inputs ``e / e_scale`` and ``e_dot / e_dot_scale`` in [-1, 1] (7 triangles each,
    NeH..PoH); output ``d_f`` in ``[d_min, d_max]``, 4 triangles Z, S, M, B; rule
    ``out = (|i| + |j| + 1) // 2`` over indices -3..3, i.e. the factor grows with the
    distance from the sliding surface and is smallest on it (where the switching
    gain only makes chattering).

    Returns
    -------
    FuzzySystem
    """
    from robofdc.fuzzy import FuzzySystem, FuzzyVariable, triangle_partition
    from robofdc.fuzzy.tables import SEVEN_LABELS
    out_labels = ("Z", "S", "M", "B")
    rules = [[(abs(i) + abs(j) + 1) // 2 for j in range(-3, 4)] for i in range(-3, 4)]
    return FuzzySystem(
        e=FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), SEVEN_LABELS),
                        unit="scaled error"),
        e_dot=FuzzyVariable("e_dot", (-1.0, 1.0), triangle_partition((-1.0, 1.0), SEVEN_LABELS),
                            unit="scaled error rate"),
        out=FuzzyVariable("d_f", (gains.d_min, gains.d_max),
                          triangle_partition((gains.d_min, gains.d_max), out_labels), unit="1"),
        rules=rules, n_points=n_points, name="amfbvsc_tuning")


@dataclass(frozen=True)
class BVSC:
    """Backstepping variable-structure controller (Eq. 42-54) on a nominal model.

    Parameters
    ----------
    model : RobotModel
        Nominal model (never the plant).
    gains : BacksteppingGains
        Surface, backstepping and switching gains.

    Notes
    -----
    Uses no observer: ``est`` is ignored. Velocity from the differentiated,
    filtered measurement.
    """

    model: RobotModel
    gains: BacksteppingGains = field(default_factory=BacksteppingGains)
    name: str = "BVSC"

    # the parts switched on; subclasses override
    _fuzzy = False
    _adaptive = False
    _observer = False

    def _fuzzy_gains(self) -> FuzzyPIDGains:
        return getattr(self, "fuzzy", None) or FuzzyPIDGains()

    def _obs_gains(self) -> ObserverFeedbackGains:
        return getattr(self, "observer", None) or ObserverFeedbackGains()

    def _adapt_gains(self) -> AdaptiveGains:
        return getattr(self, "adaptive", None) or AdaptiveGains()

    def __post_init__(self) -> None:
        if not isinstance(self.gains, BacksteppingGains):
            raise bad("gains", "a BacksteppingGains", type(self.gains).__name__)
        fg = self._fuzzy_gains()
        pd = table2_pd(n_points=fg.n_points).compiled()
        ad = adaptive_fuzzy(self._adapt_gains(), fg.n_points).compiled() if self._adaptive else pd
        object.__setattr__(self, "_fz", (pd, ad))

    def flags(self) -> np.ndarray:
        """The kernel's flag vector (``F_*`` order)."""
        og = self._obs_gains()
        obs = self._observer
        adapt = 0
        if self._adaptive:
            adapt = (ADAPT_DISTURBANCE if self._adapt_gains().adaptation == "disturbance"
                     else ADAPT_PRINTED)
        return np.array([self._fuzzy, adapt, obs and og.use_observer_velocity,
                         obs and og.compensate_fault, obs and og.sensor_offset_estimation],
                        dtype=np.int64)

    def gain_vector(self, dt: float) -> np.ndarray:
        """The kernel's gain vector (``G_*`` order) for control period ``dt`` (s)."""
        b, f, o, ad = self.gains, self._fuzzy_gains(), self._obs_gains(), self._adapt_gains()
        g = np.empty(N_GAINS)
        g[G_DT], g[G_K1], g[G_K2] = dt, b.k1_per_s, b.k2
        g[G_Z1], g[G_Z2], g[G_Z3] = b.zeta1_per_s, b.zeta2_per_s, b.zeta3_per_s
        g[G_MU1], g[G_MU2] = b.mu1_rad_s3, b.mu2_rad_s3
        g[G_ALPHA_V] = lowpass_alpha(b.velocity_cutoff_hz, dt)
        g[G_E], g[G_DE], g[G_U] = f.e_gain, f.e_dot_gain, f.u_gain
        g[G_KI], g[G_PILIM] = f.pi_gain_per_s, f.pi_limit_Nm
        g[G_ALPHA_TH] = lowpass_alpha(o.fault_cutoff_hz, dt)
        g[G_ALPHA_HP] = lowpass_alpha(o.fault_highpass_hz, dt) if o.fault_highpass_hz > 0 else 0.0
        g[G_JUMP] = o.jump_threshold_rad
        g[G_AD_E], g[G_AD_DE] = ad.e_scale_rad, ad.e_dot_scale_rad_s
        g[G_HOLD] = float(round(o.jump_hold_s / dt))
        g[G_AD_MU], g[G_AD_PHI] = ad.mu_rad_s2, ad.boundary_rad_s
        # the fuzzy inputs of the disturbance reading: v2 and its rate, scaled as the v2
        # of an error of e_scale (e_dot_scale) at rest
        kv = b.k1_per_s + b.zeta1_per_s * b.k2
        g[G_AD_VS], g[G_AD_VDS] = kv * ad.e_scale_rad, kv * ad.e_dot_scale_rad_s
        return g

    def init(self, y0: np.ndarray, ref0: Reference, dt: float) -> BVSCState:
        """Initial state: surfaces, integrals and offset zero, velocity the reference's.

        Parameters
        ----------
        y0 : ndarray of shape (n_runs, n_joints)
            First measurement, rad.
        ref0 : Reference
            Reference at ``t = 0``.
        dt : float
            Control period, s.
        """
        y0 = np.ascontiguousarray(y0, dtype=float)
        z = np.zeros_like(y0)
        v0 = np.ascontiguousarray(np.broadcast_to(ref0.qd, y0.shape), dtype=float)
        return BVSCState(y0.copy(), v0.copy(), v0.copy(), z, z.copy(), z.copy(), z.copy(),
                         z.copy(), z.copy(), z.copy())

    def compiled_tick(self, dt: float, feedback: bool) -> CompiledController | None:
        """:meth:`step` of one robot compiled (:class:`~robofdc.sim.CompiledController`);
        None for a controller reading an observer in a loop without one (``step`` refuses)."""
        if self._observer and not feedback:
            return None
        with_network = bool(self.flags()[F_COMP]) and getattr(self, "network", None) is not None
        return CompiledController(bvsc_tick, (self.model.params, self._fz[0], self._fz[1],
                                              self.gain_vector(dt), self.flags(),
                                              self._observer, with_network))

    def step(self, state: BVSCState, y: np.ndarray, ref: Reference,
             est: ObserverOutput | None, dt: float) -> tuple[BVSCState, np.ndarray]:
        """One control tick.

        Parameters
        ----------
        state : BVSCState
        y : ndarray of shape (n_runs, n_joints)
            Measured position, rad.
        ref : Reference
            Reference at this tick, each of shape (n_joints,) or (n_runs, n_joints).
        est : ObserverOutput or None
            Feedback observer's output (required by MFBVSC and AMFBVSC).
        dt : float
            Control period, s.

        Returns
        -------
        state : BVSCState
        tau : ndarray of shape (n_runs, n_joints)
            Torque to hold over the next period, N*m.
        """
        y = np.ascontiguousarray(y, dtype=float)
        shape = y.shape
        if self._observer:
            if est is None:
                raise bad(f"{self.name} feedback", "an observer output (simulate(..., "
                          "feedback='ANHVSO'))", None)
            x2 = np.ascontiguousarray(est.velocity, dtype=float)
            theta = np.ascontiguousarray(lumped_disturbance(est, getattr(self, "network", None))
                                         if self.flags()[F_COMP] else est.fault, dtype=float)
        else:
            x2 = theta = y
        # copies: writable, so shared and per-run references share one compiled kernel
        qr, qdr, qddr = (np.array(np.broadcast_to(x, shape), dtype=float, order="C")
                         for x in ref)
        out = [np.empty(shape) for _ in range(len(BVSCState._fields) + 1)]
        kernel = bvsc_batch if use_parallel(shape[0]) else bvsc_serial
        kernel(self.model.params, self._fz[0], self._fz[1], y, x2, theta, qr, qdr, qddr,
               *state, self.gain_vector(dt), self.flags(), *out)
        return BVSCState(*out[:-1]), out[-1]


class RealTimeLoop:
    """One robot, one control tick as a plain call: ANHVSO output, controller, ANHVSO step.

    For a user's 1 kHz loop. All arrays are preallocated; :meth:`step` is one compiled
    call (:func:`bvsc_core` and the observer's single-robot kernel) and returns the
    torque. The model, fuzzy tables, network and gains -- all immutable -- are frozen
    into a kernel compiled for this instance (a few seconds at construction), which
    halves the per-call cost of passing them as arguments. The result equals the batch
    path of :func:`robofdc.sim.simulate` for the same inputs bit for bit (tested).

    Parameters
    ----------
    controller : BVSC, FBVSC, MFBVSC or AMFBVSC
    observer : SlidingObserver
        Feedback observer (e.g. ``observer_bank(nominal, net)["ANHVSO"]``).
    dt : float
        Control period, s.
    y0 : ndarray of shape (n_joints,)
        First measurement, rad.
    qd_ref0 : ndarray of shape (n_joints,)
        Reference velocity at the start, rad/s.

    Examples
    --------
    >>> loop = RealTimeLoop(AMFBVSC(nominal), observer, 1e-3, y0, qd0)  # doctest: +SKIP
    >>> tau = loop.step(y, q_ref, qd_ref, qdd_ref)                       # doctest: +SKIP
    """

    def __init__(self, controller: BVSC, observer, dt: float, y0: np.ndarray,
                 qd_ref0: np.ndarray) -> None:
        if not isinstance(controller, BVSC):
            raise bad("controller", "a BVSC-family controller", type(controller).__name__)
        if getattr(controller, "network", None) is not None and controller.flags()[F_COMP]:
            raise bad("controller", "no torque network in the fault compensation (not "
                      "compiled into the real-time tick)", "a network")
        y0 = np.ascontiguousarray(y0, dtype=float).reshape(1, -1)
        ref0 = Reference(y0[0], np.asarray(qd_ref0, dtype=float), np.zeros(y0.shape[1]))
        self.controller = controller
        self.observer = observer
        self.dt = float(dt)
        n = y0.shape[1]
        cstate = [a[0] for a in controller.init(y0, ref0, dt)]
        # one robot: (1, ...) arrays -> their row; per-run scalars (1,) -> length-1
        ostate = [a[0] if a.ndim >= 2 else a[0:1] for a in observer.init(y0, dt)]
        # every mutable array in one buffer, one argument: numba unboxes each array
        # argument on every call (12 arguments, two of them tuples, cost 2.6 us a call)
        scratch = [a for fz in (controller._fz[0], controller._fz[1], observer._fz)
                   for a in fuzzy_scratch(fz)]
        parts = (cstate + ostate + [np.empty((9, n)), np.empty(n), np.empty(n),
                                    np.empty((4, n))] + scratch)
        sizes = [a.size for a in parts]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._buf = np.empty(int(offsets[-1]))
        views = []
        for a, o in zip(parts, offsets[:-1]):
            v = self._buf[o:o + a.size].reshape(a.shape)
            v[...] = a
            views.append(v)
        self._cstate = tuple(views[:10])
        self._ostate = tuple(views[10:22])
        self._tau = np.empty(n)
        self._tick = _make_tick(controller.model.params, controller._fz[0], controller._fz[1],
                                controller.gain_vector(dt), controller.flags(), observer._kind,
                                observer._use_nn, observer._uses_fuzzy, observer._gv,
                                observer.nominal.params, observer._net, observer._fz, self.dt,
                                n, tuple(int(o) for o in offsets[:-1]),
                                tuple(a.size for a in scratch))

    def step(self, y: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray,
             tau_meas: np.ndarray | None = None) -> np.ndarray:
        """One tick.

        Parameters
        ----------
        y : ndarray of shape (n_joints,), float64, contiguous
            Measured position, rad.
        q_ref, qd_ref, qdd_ref : ndarray of shape (n_joints,), float64
            Reference, rad, rad/s, rad/s^2.
        tau_meas : ndarray of shape (n_joints,), optional
            Torque the observer reads (default: the commanded torque), N*m.

        Returns
        -------
        ndarray of shape (n_joints,)
            Torque to apply, N*m (an internal buffer, overwritten by the next call).
        """
        self._tick(self._buf, y, q_ref, qd_ref, qdd_ref,
                   self._tau if tau_meas is None else tau_meas, tau_meas is None, self._tau)
        return self._tau


# the observer's tick compiled as a call: numba cannot inline into the real-time tick's
# closure
_advance_call = nb.njit(cache=True, nogil=True, _nrt=False)(advance_into.py_func)


def _make_tick(p, fz_pd, fz_ad, g, flags, kind, use_nn, use_fz, gv, po, net, fzo, dt, n, off,
               fsz):
    """Compile one tick with the immutable arguments frozen in as constants.

    ``off``: offsets in the state buffer of the 10 controller arrays, the 12 observer
    arrays (``ObserverState`` order; ``mass`` of n x n, ``age`` of 1), the observer's
    scratch (9 x n), the two feedback buffers (n each), the controller's scratch (4 x n)
    and the fuzzy scratch ``(f, work)`` of Table 2, Eq. 58's system and Table 1, of
    sizes ``fsz``. The tick allocates nothing.
    """
    m = n * n

    @nb.njit
    def tick(buf, y, qr, qdr, qddr, tau_obs, use_cmd, tau):
        c0 = buf[off[0]:off[0] + n]
        c1 = buf[off[1]:off[1] + n]
        c2 = buf[off[2]:off[2] + n]
        c3 = buf[off[3]:off[3] + n]
        c4 = buf[off[4]:off[4] + n]
        c5 = buf[off[5]:off[5] + n]
        c6 = buf[off[6]:off[6] + n]
        c7 = buf[off[7]:off[7] + n]
        c8 = buf[off[8]:off[8] + n]
        c9 = buf[off[9]:off[9] + n]
        x1 = buf[off[10]:off[10] + n]
        x2 = buf[off[11]:off[11] + n]
        dl = buf[off[12]:off[12] + n]
        z = buf[off[13]:off[13] + n]
        mass = buf[off[14]:off[14] + m].reshape((n, n))
        r = buf[off[15]:off[15] + n]
        th = buf[off[16]:off[16] + n]
        wp = buf[off[17]:off[17] + n]
        up = buf[off[18]:off[18] + n]
        age = buf[off[19]:off[19] + 1]
        tnn = buf[off[20]:off[20] + n]
        ro = buf[off[21]:off[21] + n]
        tmp = buf[off[22]:off[22] + 9 * n].reshape((9, n))
        theta_buf = buf[off[23]:off[23] + n]
        x2_buf = buf[off[24]:off[24] + n]
        work = buf[off[25]:off[25] + 4 * n].reshape((4, n))
        pd_f = buf[off[26]:off[26] + fsz[0]]
        pd_w = buf[off[27]:off[27] + fsz[1]]
        ad_f = buf[off[28]:off[28] + fsz[2]]
        ad_w = buf[off[29]:off[29] + fsz[3]]
        ob_f = buf[off[30]:off[30] + fsz[4]]
        ob_w = buf[off[31]:off[31] + fsz[5]]
        # the observer's output (formed before the step), as Observer.output gives it
        for i in range(n):
            theta_buf[i] = th[i]
            x2_buf[i] = x2[i]
        bvsc_core(p, fz_pd, fz_ad, y, x2_buf, theta_buf, qr, qdr, qddr,
                  c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, g, flags,
                  c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, tau, work, pd_f, pd_w, ad_f, ad_w)
        tq = tau if use_cmd else tau_obs
        _advance_call(kind, use_nn, use_fz, gv, po, net, fzo, x1, x2, dl, z, mass, r, th,
                      wp, up, age, tnn, ro, y, tq, dt, tmp, ob_f, ob_w)

    return tick
