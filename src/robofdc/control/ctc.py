"""Computed-torque PID on the nominal model: the loop's baseline controller.

``tau = FD_nom^-1(y, v_hat, qdd_ref + Kd (qd_ref - v_hat) + Kp (q_ref - y) + Ki int e)``,
i.e. one nominal inverse-dynamics (RNEA) call per tick. With a triple pole at
``-w`` the error dynamics ``e''' + Kd e'' + Kp e' + Ki e = 0`` give ``Kd = 3w``,
``Kp = 3w^2``, ``Ki = w^3``. The integral term removes the steady error caused by the
friction the nominal model does not have. The velocity ``v_hat`` is the measured
position differentiated and low-pass filtered (first order, ``velocity_cutoff_hz``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.robots import RobotModel
from robofdc.sim.interfaces import CompiledController, ObserverOutput
from robofdc.sim.plant import use_parallel
from robofdc.trajectory import Reference


class CTCState(NamedTuple):
    """Baseline controller state, each (n_runs, n_joints)."""

    y_prev: np.ndarray      # last measured position, rad
    v_hat: np.ndarray       # filtered velocity estimate, rad/s
    e_int: np.ndarray       # integral of the position error, rad*s


@nb.njit(cache=True)
def _ctc_core(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
              v_out, e_out, tau_out, a):
    # one robot, arrays of shape (n,); v_out, e_out may alias v_hat, e_int
    for i in range(y.shape[0]):
        raw = (y[i] - y_prev[i]) / dt
        v = v_hat[i] + alpha * (raw - v_hat[i])
        e = q_ref[i] - y[i]
        ei = e_int[i] + e * dt
        v_out[i] = v
        e_out[i] = ei
        a[i] = qdd_ref[i] + kd * (qd_ref[i] - v) + kp * e + ki * ei
    dyn.inverse_dynamics(p, y, v_out, a, tau_out)


@nb.njit(cache=True)
def _ctc_row(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
             v_out, e_out, tau_out, a, r):
    _ctc_core(p, y[r], y_prev[r], v_hat[r], e_int[r], q_ref[r], qd_ref[r], qdd_ref[r], kp, kd,
              ki, alpha, dt, v_out[r], e_out[r], tau_out[r], a[r])


@nb.njit(cache=True, nogil=True)
def ctc_tick(prm, s, r, y, est, qr, qdr, qddr, tau):
    """:meth:`ComputedTorquePID.step` of run ``r``, in place: the hook of the compiled
    closed loop (:class:`~robofdc.sim.CompiledController`)."""
    p, kp, kd, ki, alpha, dt = prm
    _ctc_core(p, y, s.y_prev[r], s.v_hat[r], s.e_int[r], qr, qdr, qddr, kp, kd, ki, alpha, dt,
              s.v_hat[r], s.e_int[r], tau, np.empty(y.shape[0]))
    s.y_prev[r][:] = y


# Two loops over one row kernel: thread dispatch costs more than it saves for a few
# robots (a single real-time robot in particular).
@nb.njit(cache=True, nogil=True)
def _ctc_serial(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
                v_out, e_out, tau_out, a):
    for r in range(y.shape[0]):
        _ctc_row(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
                 v_out, e_out, tau_out, a, r)


@nb.njit(cache=True, parallel=True, nogil=True)
def _ctc_parallel(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
                  v_out, e_out, tau_out, a):
    for r in nb.prange(y.shape[0]):
        _ctc_row(p, y, y_prev, v_hat, e_int, q_ref, qd_ref, qdd_ref, kp, kd, ki, alpha, dt,
                 v_out, e_out, tau_out, a, r)


@dataclass(frozen=True)
class ComputedTorquePID:
    """Computed-torque PID on a nominal model.

    Parameters
    ----------
    model : RobotModel
        Nominal model (never the plant).
    bandwidth_rad_s : float
        Triple pole of the error dynamics, rad/s.
    velocity_cutoff_hz : float
        Cut-off of the velocity low-pass, Hz.
    """

    model: RobotModel
    bandwidth_rad_s: float = 15.0
    velocity_cutoff_hz: float = 40.0
    name: str = "CTC"

    def init(self, y0: np.ndarray, ref0: Reference, dt: float) -> CTCState:
        """Initial state: the last measurement ``y0``, the velocity estimate at the
        reference velocity, zero error integral.

        Parameters
        ----------
        y0 : ndarray of shape (n_runs, n_joints)
            First measured position, rad.
        ref0 : Reference
            Reference at the first tick (``qd`` in rad/s).
        dt : float
            Control period, s (unused: the state does not depend on it).

        Returns
        -------
        CTCState
            Arrays of shape (n_runs, n_joints).
        """
        y0 = np.ascontiguousarray(y0, dtype=float)
        v0 = np.ascontiguousarray(np.broadcast_to(ref0.qd, y0.shape), dtype=float)
        return CTCState(y0.copy(), v0.copy(), np.zeros_like(y0))

    def compiled_tick(self, dt: float, feedback: bool) -> CompiledController:
        """:meth:`step` of one robot compiled (:class:`~robofdc.sim.CompiledController`;
        ``dt`` in s, ``feedback`` ignored)."""
        w = self.bandwidth_rad_s
        tf = 1.0 / (2.0 * np.pi * self.velocity_cutoff_hz)
        return CompiledController(ctc_tick, (self.model.params, 3.0 * w * w, 3.0 * w, w ** 3,
                                             dt / (tf + dt), dt))

    def step(self, state: CTCState, y: np.ndarray, ref: Reference,
             est: ObserverOutput | None, dt: float) -> tuple[CTCState, np.ndarray]:
        """One control tick: ``tau = RNEA_nom(y, v_hat, qdd_ref + Kd (qd_ref - v_hat)
        + Kp (q_ref - y) + Ki int e)`` (the module's equation).

        Parameters
        ----------
        state : CTCState
            Previous measurement (rad), velocity estimate (rad/s), error integral (rad*s).
        y : ndarray of shape (n_runs, n_joints)
            Measured position, rad.
        ref : Reference
            Reference position (rad), velocity (rad/s), acceleration (rad/s^2) of this
            tick, each broadcastable to (n_runs, n_joints).
        est : ObserverOutput or None
            Ignored (the baseline reads no observer).
        dt : float
            Control period, s.

        Returns
        -------
        state : CTCState
            State at the next tick.
        tau : ndarray of shape (n_runs, n_joints)
            Torque to hold over the next period, N*m.
        """
        w = self.bandwidth_rad_s
        tf = 1.0 / (2.0 * np.pi * self.velocity_cutoff_hz)
        shape = y.shape
        v = np.empty(shape)
        e = np.empty(shape)
        tau = np.empty(shape)
        a = np.empty(shape)
        # copies: writable, so shared and per-run references share one compiled kernel
        qr, qdr, qddr = (np.array(np.broadcast_to(x, shape), dtype=float, order="C")
                         for x in ref)
        kernel = _ctc_parallel if use_parallel(shape[0]) else _ctc_serial
        kernel(self.model.params, y, state.y_prev, state.v_hat, state.e_int, qr, qdr, qddr,
               3.0 * w * w, 3.0 * w, w ** 3, dt / (tf + dt), dt, v, e, tau, a)
        return CTCState(y.copy(), v, e), tau


def baseline_controller(scenario, nominal: RobotModel) -> ComputedTorquePID:
    """The loop's baseline controller of a scenario: computed-torque PID on ``nominal``
    with the gains of ``scenario.controller`` (the ``[controller]`` section).

    Parameters
    ----------
    scenario : Scenario
    nominal : RobotModel
        Nominal model (never the plant), e.g. from :func:`robofdc.scenario.build_models`.
    """
    c = scenario.controller
    return ComputedTorquePID(nominal, c.bandwidth_rad_s, c.velocity_cutoff_hz)
