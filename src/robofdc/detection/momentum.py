"""The classical residual: the generalized-momentum observer on the nominal model.

What practitioners run on a manipulator (De Luca & Mattone 2003; the survey of
Haddadin, De Luca & Albu-Schaeffer, IEEE T-RO 33(6), 2017, Sec. IV): with the
generalized momentum ``p = M(q) qd`` and ``dp/dt = tau + C^T(q, qd) qd - g(q) +
friction(qd) + tau_ext``, the residual

    r(t) = K (p(t) - p(0) - integral_0^t (tau + C^T qd - g + friction + tau_nn + r) ds)

obeys ``dr/dt = K (tau_ext - r)``: a first-order low-pass (time constant ``1/K``) of
every torque the model does not explain, with no acceleration. Here the model is the
nominal one (plus, where given, the torque network the neural observers use), and the
velocity comes from the measurement alone: the backward difference of ``y`` through a
first-order low-pass ``F`` of cut-off ``velocity_cutoff_hz``. The momentum is filtered
as a whole, ``F(M(q) dy/dt)``, and so is the model torque it is compared with
(``F`` commutes with ``d/dt``), so that the filter's lag cancels between them and the
residual of an exact model stays small while the robot accelerates; a fault reaches
``r`` through ``F`` and then the residual's own ``K / (s + K)``. Beside ``r`` the module forms
the *position-innovation step* ``d_k = y_k - y_hat_k``, ``y_hat_k`` the one-tick
extrapolation of the least-squares quadratic through the last ``step_fit_ticks``
measurements: the change of the measured position the smooth motion does not predict;
a sensor offset appears in it as one tick of its full size.

:func:`momentum_residual` is the time loop (numba, parallel over runs);
:func:`window_statistics` the two per-window statistics the rule classifier of
:mod:`robofdc.diagnosis.classical` thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.errors import bad
from robofdc.observers.network import TorqueNetwork, network_torque
from robofdc.params import check_int, check_real, param, set_field


@dataclass(frozen=True)
class MomentumSettings:
    """Gains of the classical generalized-momentum residual."""

    gain_per_s: float = param(25.0, "1/s", "K: cut-off of the residual; it reaches 63 % of a "
                              "torque step in 1/K = 40 ms and 99 % in 5/K = 0.2 s; its mean over "
                              "the first 0.1 s of a step (an onset window's faulty tail at "
                              "least) is 63 % of the step")
    velocity_cutoff_hz: float = param(10.0, "Hz", "first-order low-pass of the backward "
                                      "difference of y: the 0.001 deg encoder noise, "
                                      "differentiated at 1 kHz, is 0.025 rad/s rms raw and "
                                      "~3e-3 rad/s after it")
    step_fit_ticks: int = param(20, "-", "samples of the least-squares quadratic whose "
                                "one-tick extrapolation predicts y for the position step: "
                                "its noise is 1.25 times the encoder's (1.54 at 10), its "
                                "bias on the default family's noise-free motion at most "
                                "0.09 of the encoder's std (0.27 at 30: it grows with the "
                                "cube of the span)")

    rest_hold_speed: float = param(0.02, "rad/s", "stick-aware residual: while a joint's "
                                   "filtered velocity is below this, its friction is "
                                   "unknown (whatever holds it), so its residual is held "
                                   "(as ObserverGains.rest_hold_speed, the same 0.02 rad/s "
                                   "and reason); 0: never held")

    def __post_init__(self) -> None:
        set_field(self, "rest_hold_speed", check_real("rest_hold_speed", self.rest_hold_speed,
                                                      low=0.0, high=1e3))
        set_field(self, "gain_per_s", check_real("gain_per_s", self.gain_per_s, low=0.0,
                                                 low_open=True, high=1e4))
        set_field(self, "velocity_cutoff_hz", check_real(
            "velocity_cutoff_hz", self.velocity_cutoff_hz, low=0.0, low_open=True, high=1e5))
        set_field(self, "step_fit_ticks", check_int("step_fit_ticks", self.step_fit_ticks,
                                                    low=3, high=10_000))

    def prediction_weights(self) -> np.ndarray:
        """Weights ``w`` of shape (step_fit_ticks,): ``sum_a w_a y_{k-L+a}`` is the
        least-squares quadratic through ``y_{k-L} .. y_{k-1}`` evaluated at tick ``k``."""
        L = self.step_fit_ticks
        s = np.arange(-L, 0, dtype=float)
        X = np.stack([np.ones(L), s, s * s], axis=1)
        return np.linalg.solve(X.T @ X, X.T)[0]  # the fit's value at s = 0

    def alpha(self, dt: float) -> float:
        """Discrete low-pass factor ``1 - exp(-2 pi f_c dt)`` of the velocity filter."""
        return 1.0 - math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * dt)


class MomentumResidual(NamedTuple):
    """The classical residual over recorded runs.

    Attributes
    ----------
    torque_residual : ndarray of shape (n_runs, n_steps, n_joints)
        ``r``, N*m (zero at the first two ticks: the filter starts at tick 1).
    velocity : ndarray of shape (n_runs, n_steps, n_joints)
        Filtered velocity ``v`` from the measurement, rad/s.
    position_step : ndarray of shape (n_runs, n_steps, n_joints)
        ``d_k = y_k - y_hat_k``, rad (zero for the first ``step_fit_ticks`` ticks).
    """

    torque_residual: np.ndarray
    velocity: np.ndarray
    position_step: np.ndarray


@nb.njit(cache=True, parallel=True)
def _momentum_batch(p, net, Y, TAU, dt, K, alpha, w, hold, R, V, D):
    N, T, n = Y.shape
    L = w.shape[0]
    for k in nb.prange(N):
        mass = np.empty((n, n))
        ct = np.empty(n)
        grav = np.empty(n)
        fr = np.empty(n)
        tnn = np.empty(n)
        raw = np.empty(n)
        z = np.zeros(n)
        r = np.zeros(n)
        v = np.zeros(n)
        pf = np.zeros(n)
        mf = np.zeros(n)
        for i in range(n):
            R[k, 0, i] = 0.0
            V[k, 0, i] = 0.0
            D[k, 0, i] = 0.0
        for t in range(1, T):
            q0 = Y[k, t - 1]
            if t > 1:  # model torque over [t-1, t] at the prior state, tau held
                dyn.coriolis_transpose_torque(p, q0, v, ct)
                dyn.gravity_torque(p, q0, grav)
                dyn.friction_torque(p, v, fr)
                network_torque(net[0], net[1], net[2], net[3], net[4], net[5], net[6],
                               net[7], net[8], net[9], net[10], q0, v, TAU[k, t - 1], tnn)
                for i in range(n):
                    m = TAU[k, t - 1, i] + tnn[i] + fr[i] + ct[i] - grav[i]
                    mf[i] = m if t == 2 else mf[i] + alpha * (m - mf[i])
                    z[i] += dt * (mf[i] + r[i])
            for i in range(n):
                raw[i] = (Y[k, t, i] - q0[i]) / dt
                if t >= L:  # y less its extrapolation from the last L samples
                    pred = 0.0
                    for a in range(L):
                        pred += w[a] * Y[k, t - L + a, i]
                    D[k, t, i] = Y[k, t, i] - pred
                else:
                    D[k, t, i] = 0.0
                # the first difference starts the filter (the robot is generally moving)
                v[i] = raw[i] if t == 1 else v[i] + alpha * (raw[i] - v[i])
            dyn.mass_matrix(p, Y[k, t], mass)
            for i in range(n):
                pm = 0.0
                for j in range(n):
                    pm += mass[i, j] * raw[j]
                # the momentum and the model torque through the same low-pass: its lag
                # cancels in their difference instead of showing as d/dt of M qdd lag
                pf[i] = pm if t == 1 else pf[i] + alpha * (pm - pf[i])
                if t == 1:
                    z[i] = pf[i]  # p(0): the residual starts at zero
                if abs(v[i]) < hold:  # at rest: hold r, restart the integral from it
                    z[i] = pf[i] - r[i] / K
                else:
                    r[i] = K * (pf[i] - z[i])
                R[k, t, i] = r[i]
                V[k, t, i] = v[i]


def momentum_residual(nominal, y: np.ndarray, tau: np.ndarray, dt: float,
                      settings: MomentumSettings | None = None,
                      network: TorqueNetwork | None = None) -> MomentumResidual:
    """The generalized-momentum residual and the position-innovation step.

    Parameters
    ----------
    nominal : RobotModel
        Model of the residual (never the plant).
    y : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position, rad.
    tau : ndarray of shape (n_runs, n_steps, n_joints)
        Measured torque, N*m (``tau[:, k]`` held over ``[t_k, t_k+1]``).
    dt : float
        Tick period, s.
    settings : MomentumSettings, optional
    network : TorqueNetwork, optional
        Learned torque ``tau_nn(q, qd)`` added to the model's (None: the nominal model
        alone).

    Returns
    -------
    MomentumResidual
    """
    s = settings if settings is not None else MomentumSettings()
    y = np.ascontiguousarray(y, dtype=float)
    tau = np.ascontiguousarray(tau, dtype=float)
    n = nominal.n_joints
    if y.ndim != 3 or y.shape != tau.shape or y.shape[2] != n:
        raise bad("y, tau", f"arrays of equal shape (n_runs, n_steps, {n})",
                  (y.shape, tau.shape))
    dt = check_real("dt", dt, low=0.0, low_open=True)
    net = (network if network is not None else TorqueNetwork.zeros(n)).arrays()
    out = [np.empty(y.shape) for _ in range(3)]
    _momentum_batch(nominal.params, net, y, tau, dt, s.gain_per_s, s.alpha(dt),
                    s.prediction_weights(), s.rest_hold_speed, *out)
    return MomentumResidual(*out)


@nb.njit(cache=True, parallel=True)
def _window_stats(R, D, run, start, window, tail, out_t, out_s):
    for m in nb.prange(run.shape[0]):
        k = run[m]
        s0 = start[m]
        for i in range(R.shape[2]):
            acc = 0.0
            for t in range(s0 + window - tail, s0 + window):
                acc += R[k, t, i]
            out_t[m, i] = abs(acc / tail)
            big = 0.0
            for t in range(s0, s0 + window):
                a = abs(D[k, t, i])
                if a > big:
                    big = a
            out_s[m, i] = big


def window_statistics(res: MomentumResidual, run: np.ndarray, start: np.ndarray,
                      window: int, tail: int) -> tuple[np.ndarray, np.ndarray]:
    """The two statistics per window and joint of the classical rule.

    * persistent torque: ``|mean r|`` over the window's last ``tail`` ticks, N*m (a
      step fault that began at least ``tail`` ticks before the window's end has the
      residual near its size there; a transient has decayed);
    * position step: ``max |d_k|`` over the window, rad.

    Parameters
    ----------
    res : MomentumResidual
        Of ``n_runs`` runs.
    run, start : ndarray of shape (n_windows,), int
        Run (index into ``res``) and first tick of each window.
    window, tail : int
        Window length and the torque statistic's tail, ticks (``1 <= tail <= window``).

    Returns
    -------
    torque, step : ndarray of shape (n_windows, n_joints), float64
    """
    if not 1 <= tail <= window:
        raise bad("tail", f"ticks in [1, window = {window}]", tail)
    run = np.ascontiguousarray(run, dtype=np.int64)
    start = np.ascontiguousarray(start, dtype=np.int64)
    n_steps = res.torque_residual.shape[1]
    if run.size and (start.min() < 0 or start.max() + window > n_steps):
        raise bad("start", f"windows inside the {n_steps} recorded ticks",
                  (int(start.min()), int(start.max()) + window))
    n = res.torque_residual.shape[2]
    out_t = np.empty((run.size, n))
    out_s = np.empty((run.size, n))
    _window_stats(res.torque_residual, res.position_step, run, start, int(window), int(tail),
                  out_t, out_s)
    return out_t, out_s
