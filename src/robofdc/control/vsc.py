"""VSC: sliding-mode computed-torque control with fault compensation (paper Eq. 41).

Eq. 41, ``U_VSC = U_f + U_M``, read in its standard form per joint with
``e = q - q_ref``::

    U_f  = M_nom(q) [-mu1 sgn(e) - mu2 sgn(e_dot)]                 (switching part)
    U_M  = M_nom(q) [qdd_ref - kd e_dot - kp e] + C_nom qd + g_nom  (model part)
    U_VSC = U_f + U_M - LPF(Theta_hat)                           (alpha^-1 Theta_hat)

``alpha = M^-1``, ``beta = C``, ``gamma = g`` of the printed equation are the nominal
model (one inverse-dynamics call); the pair ``mu1 sgn(e) + mu2 sgn(e_dot)`` is the
twisting algorithm (finite-time for ``mu1 > mu2``), the printed
``mu1 d/dt{...}`` the linear PD part. The discontinuity enters the torque directly,
which is what makes the VSC chatter (``M_nom (mu1 + mu2)`` N*m steps).

Velocity: ``y`` differentiated and low-pass filtered (first order), as in the
computed-torque baseline. The fault estimate ``Theta_hat`` is the feedback
observer's ``est.fault`` (N*m) when the loop has one; without it the term is zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.control.bvsc import lowpass_alpha, lumped_disturbance
from robofdc.control.gains import VSCGains
from robofdc.errors import bad
from robofdc.robots import RobotModel
from robofdc.sim.interfaces import CompiledController, ObserverOutput
from robofdc.sim.plant import use_parallel
from robofdc.trajectory import Reference


class VSCState(NamedTuple):
    """VSC state, each of shape (n_runs, n_joints)."""

    y_prev: np.ndarray      # measured position at the previous tick, rad
    v_hat: np.ndarray       # filtered velocity estimate, rad/s
    theta_f: np.ndarray     # low-pass filtered fault estimate, N*m


@nb.njit(cache=True)
def vsc_core(p, y, theta, use_theta, qr, qdr, qddr, y_prev, v_hat, theta_f,
             kp, kd, mu1, mu2, alpha_v, alpha_th, dt, o_y_prev, o_v, o_thf, tau):
    """One VSC tick for one robot (arrays of shape (n,); see the module docstring)."""
    n = y.shape[0]
    acc = np.empty(n)
    vel = np.empty(n)
    pos = np.empty(n)
    thf = np.empty(n)
    for i in range(n):
        raw = (y[i] - y_prev[i]) / dt
        v = v_hat[i] + alpha_v * (raw - v_hat[i])
        e = y[i] - qr[i]
        ed = v - qdr[i]
        sw = mu1 * (1.0 if e > 0 else (-1.0 if e < 0 else 0.0)) \
            + mu2 * (1.0 if ed > 0 else (-1.0 if ed < 0 else 0.0))
        acc[i] = qddr[i] - kd * ed - kp * e - sw
        vel[i] = v
        pos[i] = y[i]
        thf[i] = theta_f[i] + alpha_th * (theta[i] - theta_f[i]) if use_theta else 0.0
    dyn.inverse_dynamics(p, pos, vel, acc, tau)
    for i in range(n):
        tau[i] -= thf[i]
        o_y_prev[i] = y[i]
        o_v[i] = vel[i]
        o_thf[i] = thf[i]


@nb.njit(cache=True, parallel=True)
def vsc_batch(p, y, theta, use_theta, qr, qdr, qddr, y_prev, v_hat, theta_f,
              kp, kd, mu1, mu2, alpha_v, alpha_th, dt, o_y_prev, o_v, o_thf, tau):
    """:func:`vsc_core` for each row of (n_runs, n) arrays."""
    for r in nb.prange(y.shape[0]):
        vsc_core(p, y[r], theta[r], use_theta, qr[r], qdr[r], qddr[r], y_prev[r], v_hat[r],
                 theta_f[r], kp, kd, mu1, mu2, alpha_v, alpha_th, dt, o_y_prev[r], o_v[r],
                 o_thf[r], tau[r])


@nb.njit(cache=True, nogil=True)
def vsc_serial(p, y, theta, use_theta, qr, qdr, qddr, y_prev, v_hat, theta_f,
               kp, kd, mu1, mu2, alpha_v, alpha_th, dt, o_y_prev, o_v, o_thf, tau):
    """:func:`vsc_batch` in one thread, for small batches (``use_parallel``)."""
    for r in range(y.shape[0]):
        vsc_core(p, y[r], theta[r], use_theta, qr[r], qdr[r], qddr[r], y_prev[r], v_hat[r],
                 theta_f[r], kp, kd, mu1, mu2, alpha_v, alpha_th, dt, o_y_prev[r], o_v[r],
                 o_thf[r], tau[r])


@nb.njit(cache=True, nogil=True)
def vsc_tick(prm, s, r, y, est, qr, qdr, qddr, tau):
    """:meth:`VSC.step` of run ``r``, in place: the hook of the compiled closed loop
    (:class:`~robofdc.sim.CompiledController`; ``prm`` from :meth:`VSC.compiled_tick`)."""
    p, use, with_network, kp, kd, mu1, mu2, alpha_v, alpha_th, dt = prm
    theta = y
    if use:
        theta = est[2] + est[5] if with_network else est[2]  # lumped_disturbance
    vsc_core(p, y, theta, use, qr, qdr, qddr, s[0][r], s[1][r], s[2][r], kp, kd, mu1, mu2,
             alpha_v, alpha_th, dt, s[0][r], s[1][r], s[2][r], tau)


@dataclass(frozen=True)
class VSC:
    """Variable-structure (sliding-mode) computed-torque controller (Eq. 41).

    Parameters
    ----------
    model : RobotModel
        Nominal model (never the plant).
    gains : VSCGains
    compensate_fault : bool
        Subtract the feedback observer's fault estimate (if the loop has one).
    fault_cutoff_hz : float
        Low-pass cut-off on the fault estimate, Hz.
    network : TorqueNetwork, optional
        The torque network of the feedback ANHVSO. The observer's fault estimate is
        what the nominal model *plus network* does not explain, so the compensated
        torque is ``Theta_hat + tau_nn(x1_hat, x2_hat)``: without the network term the
        friction the network learnt would no longer be compensated at all.
    """

    model: RobotModel
    gains: VSCGains = field(default_factory=VSCGains)
    compensate_fault: bool = True
    fault_cutoff_hz: float = 50.0
    name: str = "VSC"
    network: object = None

    def __post_init__(self) -> None:
        if not isinstance(self.gains, VSCGains):
            raise bad("gains", "a VSCGains", type(self.gains).__name__)
        if not self.fault_cutoff_hz > 0:
            raise bad("fault_cutoff_hz", "a number > 0", self.fault_cutoff_hz)

    def init(self, y0: np.ndarray, ref0: Reference, dt: float) -> VSCState:
        """Initial state (velocity the reference's, fault estimate zero)."""
        y0 = np.ascontiguousarray(y0, dtype=float)
        v0 = np.ascontiguousarray(np.broadcast_to(ref0.qd, y0.shape), dtype=float)
        return VSCState(y0.copy(), v0.copy(), np.zeros_like(y0))

    def compiled_tick(self, dt: float, feedback: bool) -> CompiledController:
        """:meth:`step` of one robot compiled (:class:`~robofdc.sim.CompiledController`)."""
        g = self.gains
        w = g.bandwidth_rad_s
        use = bool(self.compensate_fault and feedback)
        return CompiledController(vsc_tick, (
            self.model.params, use, self.network is not None, w * w, 2.0 * w, g.mu1_rad_s2,
            g.mu2_rad_s2, lowpass_alpha(g.velocity_cutoff_hz, dt),
            lowpass_alpha(self.fault_cutoff_hz, dt), dt))

    def step(self, state: VSCState, y: np.ndarray, ref: Reference,
             est: ObserverOutput | None, dt: float) -> tuple[VSCState, np.ndarray]:
        """One tick: arrays of shape (n_runs, n_joints); returns the state and tau (N*m)."""
        y = np.ascontiguousarray(y, dtype=float)
        shape = y.shape
        use = bool(self.compensate_fault and est is not None)
        theta = np.ascontiguousarray(lumped_disturbance(est, self.network), dtype=float) \
            if use else y
        # copies: writable, so shared and per-run references share one compiled kernel
        qr, qdr, qddr = (np.array(np.broadcast_to(x, shape), dtype=float, order="C")
                         for x in ref)
        g = self.gains
        w = g.bandwidth_rad_s
        out = [np.empty(shape) for _ in range(4)]
        kernel = vsc_batch if use_parallel(shape[0]) else vsc_serial
        kernel(self.model.params, y, theta, use, qr, qdr, qddr, *state, w * w, 2.0 * w,
               g.mu1_rad_s2, g.mu2_rad_s2, lowpass_alpha(g.velocity_cutoff_hz, dt),
               lowpass_alpha(self.fault_cutoff_hz, dt), dt, *out)
        return VSCState(*out[:3]), out[3]
