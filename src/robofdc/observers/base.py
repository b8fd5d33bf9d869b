"""Shared machinery of the four observers: state, the compiled step and time loop.

All four observers (VSO, HVSO, NHVSO, ANHVSO) are one kernel with three switches
(first-order or higher-order injection, network on/off, fuzzy adaptation on/off), so
that the step-by-step protocol (:meth:`SlidingObserver.init` / ``output`` / ``step``)
and the compiled time loop (:meth:`SlidingObserver.run`) execute the same per-robot
function, :func:`_advance`, and cannot drift apart.

Discretisation (one tick ``k``, sample period ``dt``; see ``docs/method.md``)
-------------------------------------------------------------------------------
The state is the *prior* estimate at ``t_k``. With the innovation ``w = y_k - x1``
(the position residual of Eq. 22), one step is an implicit-explicit Euler step with
Taylor-consistent increments of the integrator chain (Livne & Levant 2014): the smooth
model drift ``a_nom = M^-1 (tau + tau_nn + friction - C x2 - g)`` is explicit, the
injection terms are **implicit** (Acary & Brogliato 2010; Brogliato, Polyakov & Efimov
2020): the sign is evaluated at the error ``e+`` left *after* the step, which makes
``sgn`` a selection of the set-valued ``Sgn`` and gives the equivalent injection once
the error can be cancelled within one step, instead of switching every sample.

* VSO: ``e+ + dt mu1 Sgn(e+) = w`` gives ``s = sat(w / (dt mu1))``; then
  ``Theta = mu3 s``, ``x1 += dt (x2 + mu1 s) + dt^2/2 a_nom``,
  ``x2 += dt (a_nom + M^-1 Theta + mu2 s)``.
* HVSO family: ``e+ + dt mu1 |e+|^(2/3) sgn e+ + dt^2/2 mu7 |e+|^(1/3) sgn e+
  + dt^3/6 mu3 S(e+) = w`` (monotone, unique root: Newton on ``|e+|^(1/3)``), with
  ``S = sat(. / boundary_layer)`` (``boundary_layer = 0``: the set-valued ``Sgn``);
  then the chain increments ``x1 += dt (x2 + mu1 phi23) + dt^2/2 (a_nom + Delta +
  mu7 phi13) + dt^3/6 mu3 S``, ``x2 += dt (a_nom + Delta + mu7 phi13) + dt^2/2 mu3 S``,
  ``Delta += dt mu3 S``; ``Theta = M_nom(x1) Delta``.

Torque residual (Eq. 2-6, De Luca & Mattone 2003): with ``p = M_nom(x1) x2`` and
``d/dt p = tau + tau_nn + friction + C^T x2 - g + fault``,
``z_{k+1} = z_k + dt (tau + tau_nn + friction + C^T x2 - g + r_k)``,
``r_{k+1} = psi (p_{k+1} - z_{k+1})``: a first-order low-pass (cut-off ``psi``) of the
torque the nominal model (plus network) does not explain, computed without
acceleration. It is reported as ``torque_residual``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.errors import bad
from robofdc.fuzzy import table1_anhvso
from robofdc.fuzzy.engine import evaluate_into, fuzzy_scratch
from robofdc.observers.gains import ObserverGains
from robofdc.observers.network import TorqueNetwork, network_torque
from robofdc.sim.interfaces import CompiledObserver, ObserverOutput
from robofdc.sim.plant import use_parallel

__all__ = ["ObserverState", "SlidingObserver", "KIND_FIRST_ORDER", "KIND_HIGHER_ORDER"]

KIND_FIRST_ORDER = 0   # VSO, Eq. 8-9
KIND_HIGHER_ORDER = 1  # HVSO family, Eq. 10-21

# layout of the packed gain vector passed to the kernels
_G_MU1, _G_MU2, _G_MU3, _G_MU7, _G_PSI, _G_KE, _G_KED, _G_EPS, _G_RC, _G_RH = range(10)

_NEWTON_ITERS = 60


class ObserverState(NamedTuple):
    """State of a batch of observers (prior estimate at the current tick).

    Attributes
    ----------
    x1 : ndarray of shape (n_runs, n_joints)
        Position estimate, rad.
    x2 : ndarray of shape (n_runs, n_joints)
        Velocity estimate, rad/s.
    delta : ndarray of shape (n_runs, n_joints)
        Integral (super-twisting) state ``Delta``: lumped disturbance acceleration,
        rad/s^2 (zero for the VSO).
    z : ndarray of shape (n_runs, n_joints)
        Integral of the momentum-observer model torque, N*m*s.
    mass : ndarray of shape (n_runs, n_joints, n_joints)
        ``M_nom(x1)``, kg*m^2 (cached: used by the next step and the momentum).
    r : ndarray of shape (n_runs, n_joints)
        First-order momentum residual ``psi/(s+psi)`` (the observer's own feedback), N*m.
    theta : ndarray of shape (n_runs, n_joints)
        Fault-torque estimate, N*m.
    w_prev : ndarray of shape (n_runs, n_joints)
        Previous innovation (for the fuzzy ``e_dot``), rad.
    upsilon : ndarray of shape (n_runs, n_joints)
        Last fuzzy gain factor (1 without adaptation), dimensionless.
    age : ndarray of shape (n_runs,)
        Ticks seen, saturated at 2 (drives the two-sample start-up).
    tau_nn : ndarray of shape (n_runs, n_joints)
        Network torque the last step added to the model, N*m (zero without a network).
    r_out : ndarray of shape (n_runs, n_joints)
        Reported torque residual: ``r`` through the second pole ``residual_cutoff``
        (``r`` itself when that is 0), N*m.
    """

    x1: np.ndarray
    x2: np.ndarray
    delta: np.ndarray
    z: np.ndarray
    mass: np.ndarray
    r: np.ndarray
    theta: np.ndarray
    w_prev: np.ndarray
    upsilon: np.ndarray
    age: np.ndarray
    tau_nn: np.ndarray
    r_out: np.ndarray


# ----------------------------------------------------------------------------------- #
# compiled kernels


@nb.njit(cache=True, nogil=True)
def _cubic_root(p3, a, b, c):
    """Positive root of ``p3 v^3 + a v^2 + b v = c`` (``p3 > 0``, ``a, b >= 0``, ``c > 0``).

    The left side is increasing and convex on ``v >= 0``; Newton's method started
    from an upper bound decreases monotonically to the root.
    """
    v = (c / p3) ** (1.0 / 3.0)
    if a > 0.0:
        v = min(v, math.sqrt(c / a))
    if b > 0.0:
        v = min(v, c / b)
    for _ in range(_NEWTON_ITERS):
        f = ((p3 * v + a) * v + b) * v - c
        fp = (3.0 * p3 * v + 2.0 * a) * v + b
        if fp <= 0.0:
            break
        vn = v - f / fp
        if vn >= v or vn <= 0.0:  # converged (monotone from above) or underflow
            if vn > 0.0:
                v = vn
            break
        v = vn
    return v


@nb.njit(cache=True, nogil=True)
def _implicit_hosm(w, a, b, c, eps):
    """Root ``e`` of ``e + a phi(2/3)(e) + b phi(1/3)(e) + c S(e) = w`` and ``S(e)``.

    ``phi(p)(e) = |e|^p sgn(e)``; ``a, b, c >= 0``. ``S`` is the set-valued sign
    (``eps = 0``: implicit discretisation of ``Sgn``, Acary & Brogliato 2010) or the
    saturation ``sat(e / eps)`` (boundary layer ``eps > 0``). The left side is
    maximal monotone, so the root is unique; it is found on ``v = |e|^(1/3)``.
    """
    aw = abs(w)
    sg = 1.0 if w > 0.0 else -1.0
    if eps <= 0.0:
        if aw <= c:
            return 0.0, (w / c if c > 0.0 else 0.0)
        v = _cubic_root(1.0, a, b, aw - c)
        return sg * v * v * v, sg
    # saturated branch first: |e| >= eps
    if aw > c:
        v = _cubic_root(1.0, a, b, aw - c)
        e = v * v * v
        if e >= eps:
            return sg * e, sg
    if aw == 0.0:
        return 0.0, 0.0
    v = _cubic_root(1.0 + c / eps, a, b, aw)
    e = v * v * v
    return sg * e, sg * min(1.0, e / eps)


@nb.njit(cache=True, nogil=True)
def _advance(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
             age, tnn, ro, y, tau, dt, tmp):
    """Advance one robot's observer by one tick, in place (see module docstring).

    ``age`` is a length-1 view of the run's tick counter; ``tmp`` scratch (8, n).
    """
    if use_fz:
        ff, fw = fuzzy_scratch(fz)
    else:  # not read
        ff = fw = tmp[0]
    advance_into(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
                 age, tnn, ro, y, tau, dt, tmp, ff, fw)


@nb.njit(cache=True, nogil=True, inline="always")
def advance_into(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
                 age, tnn, ro, y, tau, dt, tmp, ff, fw):
    """:func:`_advance` over caller-provided fuzzy scratch ``ff, fw``
    (:func:`~robofdc.fuzzy.engine.fuzzy_scratch` of ``fz``): allocates nothing."""
    n = x1.shape[0]
    if age[0] == 1.0:
        # two-sample start-up: the first difference of the measurements is the initial
        # velocity (the observer is started at rest, the robot generally is not); the
        # momentum filter restarts from the corrected momentum (r = 0)
        for i in range(n):
            x2[i] += (y[i] - x1[i]) / dt
            x1[i] = y[i]
        for i in range(n):
            pm = 0.0
            for j in range(n):
                pm += mass[i, j] * x2[j]
            z[i] = pm
            r[i] = 0.0
            ro[i] = 0.0
    if age[0] < 2.0:
        age[0] += 1.0
    mu1 = gv[_G_MU1]
    mu2 = gv[_G_MU2]
    mu3 = gv[_G_MU3]
    mu7 = gv[_G_MU7]
    psi = gv[_G_PSI]
    w = tmp[0]
    bias = tmp[1]
    acc = tmp[2]
    aux = tmp[3]
    ct = tmp[4]
    grav = tmp[5]
    fr = tmp[6]
    zero = tmp[7]
    for i in range(n):
        zero[i] = 0.0
        w[i] = y[i] - x1[i]
    if use_fz:  # Eq. 18-20: Upsilon from the scaled residual and its rate (Table 1)
        ke = gv[_G_KE]
        ked = gv[_G_KED]
        for i in range(n):
            up[i] = evaluate_into(fz, ke * w[i], ked * (w[i] - wp[i]) / dt, ff, fw)
            wp[i] = w[i]
    if use_nn:
        network_torque(net[0], net[1], net[2], net[3], net[4], net[5], net[6], net[7],
                       net[8], net[9], net[10], x1, x2, tau, tnn)
    else:
        for i in range(n):
            tnn[i] = 0.0
    # model drift a_nom = M^-1 (tau + tau_nn - (C x2 + g - friction)), explicit
    dyn.inverse_dynamics(p, x1, x2, zero, bias)
    for i in range(n):
        aux[i] = tau[i] + tnn[i] - bias[i]
    dyn.cholesky_solve(mass, aux, acc)
    # momentum-channel terms at the prior state (before x1, x2 change)
    dyn.coriolis_transpose_torque(p, x1, x2, ct)
    dyn.gravity_torque(p, x1, grav)
    dyn.friction_torque(p, x2, fr)
    for i in range(n):
        z[i] += dt * (tau[i] + tnn[i] + fr[i] + ct[i] - grav[i] + r[i])

    h2 = 0.5 * dt * dt
    if kind == KIND_FIRST_ORDER:
        for i in range(n):
            s = w[i] / (dt * mu1)
            s = min(1.0, max(-1.0, s))
            th[i] = mu3 * s          # Eq. 9
            bias[i] = s              # keep s
        dyn.cholesky_solve(mass, th, aux)  # M^-1 Theta
        for i in range(n):
            s = bias[i]
            x1[i] = x1[i] + dt * (x2[i] + mu1 * s) + h2 * acc[i]
            x2[i] = x2[i] + dt * (acc[i] + aux[i] + mu2 * s)
    else:
        h3 = dt * dt * dt / 6.0
        for i in range(n):
            k3 = mu3 * up[i]   # Eq. 18: mu3_new = mu3 * Upsilon
            k7 = mu7 * up[i]   #          mu7_new = mu7 * Upsilon
            ep, s = _implicit_hosm(w[i], dt * mu1, h2 * k7, h3 * k3, gv[_G_EPS])
            ae = abs(ep)
            f13 = math.copysign(ae ** (1.0 / 3.0), ep) if ae > 0.0 else 0.0
            f23 = math.copysign(ae ** (2.0 / 3.0), ep) if ae > 0.0 else 0.0
            d0 = dl[i]
            # Taylor-consistent increments of the chain x1' = x2, x2' = a + Delta, Delta' = .
            x1[i] += dt * (x2[i] + mu1 * f23) + h2 * (acc[i] + d0 + k7 * f13) + h3 * k3 * s
            x2[i] += dt * (acc[i] + d0 + k7 * f13) + h2 * k3 * s
            dl[i] = d0 + dt * k3 * s
        # Theta = M_nom Delta: the integral state in N*m (Eq. 12, see docs/method.md)
        for i in range(n):
            t = 0.0
            for j in range(n):
                t += mass[i, j] * dl[j]
            th[i] = t
    # new mass matrix and momentum residual at the new prior state
    dyn.mass_matrix(p, x1, mass)
    hold = gv[_G_RH]
    for i in range(n):
        pm = 0.0
        for j in range(n):
            pm += mass[i, j] * x2[j]
        if abs(x2[i]) < hold:
            # joint i judged at rest: its friction is whatever holds it, so its torque
            # balance is unknown; hold r_i and restart the integral from it
            z[i] = pm - r[i] / psi
        else:
            r[i] = psi * (pm - z[i])
    # the reported residual: r through a second pole (velocity-estimate noise)
    a = 1.0 - math.exp(-gv[_G_RC] * dt) if gv[_G_RC] > 0.0 else 1.0
    for i in range(n):
        ro[i] += a * (r[i] - ro[i])


@nb.njit(cache=True, parallel=True)
def _step_batch(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
                age, tnn, ro, y, tau, dt):
    N, n = x1.shape
    for k in nb.prange(N):
        tmp = np.empty((8, n))
        _advance(kind, use_nn, use_fz, gv, p, net, fz, x1[k], x2[k], dl[k], z[k], mass[k],
                 r[k], th[k], wp[k], up[k], age[k:k + 1], tnn[k], ro[k], y[k], tau[k], dt,
                 tmp)


@nb.njit(cache=True, nogil=True)
def _step_serial(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
                 age, tnn, ro, y, tau, dt):
    # the same loop without thread dispatch: small batches from the Python protocol
    N, n = x1.shape
    tmp = np.empty((8, n))
    for k in range(N):
        _advance(kind, use_nn, use_fz, gv, p, net, fz, x1[k], x2[k], dl[k], z[k], mass[k],
                 r[k], th[k], wp[k], up[k], age[k:k + 1], tnn[k], ro[k], y[k], tau[k], dt,
                 tmp)


@nb.njit(cache=True, parallel=True)
def _run_batch(kind, use_nn, use_fz, gv, p, net, fz, x1, x2, dl, z, mass, r, th, wp, up,
               age, tnn, ro, Y, TAU, dt, o_pos, o_vel, o_fault, o_pres, o_tres, o_tnn):
    N, T, n = Y.shape
    for k in nb.prange(N):
        tmp = np.empty((8, n))
        ff, fw = fuzzy_scratch(fz)  # once per run, not per tick
        a1 = x1[k]
        a2 = x2[k]
        for t in range(T):
            for i in range(n):
                o_pos[k, t, i] = a1[i]
                o_vel[k, t, i] = a2[i]
                o_fault[k, t, i] = th[k, i]
                o_pres[k, t, i] = Y[k, t, i] - a1[i]
                o_tres[k, t, i] = ro[k, i]
                o_tnn[k, t, i] = tnn[k, i]
            advance_into(kind, use_nn, use_fz, gv, p, net, fz, a1, a2, dl[k], z[k], mass[k],
                         r[k], th[k], wp[k], up[k], age[k:k + 1], tnn[k], ro[k], Y[k, t],
                         TAU[k, t], dt, tmp, ff, fw)


@nb.njit(cache=True, nogil=True)
def _output_row(prm, s, r, y, out):  # output() of run r: the compiled loop's hook
    for i in range(y.shape[0]):
        out[0][i], out[1][i], out[2][i] = s.x1[r, i], s.x2[r, i], s.theta[r, i]
        out[3][i], out[4][i], out[5][i] = y[i] - s.x1[r, i], s.r_out[r, i], s.tau_nn[r, i]


@nb.njit(cache=True, nogil=True)
def _step_row(prm, s, r, y, tau):  # step() of run r, in place: the compiled loop's hook
    kind, use_nn, use_fz, gv, p, net, fz, dt = prm
    _advance(kind, use_nn, use_fz, gv, p, net, fz, s.x1[r], s.x2[r], s.delta[r], s.z[r],
             s.mass[r], s.r[r], s.theta[r], s.w_prev[r], s.upsilon[r], s.age[r:r + 1],
             s.tau_nn[r], s.r_out[r], y, tau, dt, np.empty((8, y.shape[0])))


@nb.njit(cache=True, parallel=True)
def _mass_batch(p, q, out):
    for k in nb.prange(q.shape[0]):
        dyn.mass_matrix(p, q[k], out[k])


# ----------------------------------------------------------------------------------- #
# the Python-facing observer


@dataclass(frozen=True, eq=False)
class SlidingObserver:
    """Base of VSO, HVSO, NHVSO and ANHVSO: the :class:`~robofdc.sim.Observer` protocol.

    Subclasses set ``_kind``, ``_uses_network``, ``_uses_fuzzy`` and ``_lipschitz``;
    everything else is shared. Parameters only: the state is an
    :class:`ObserverState` passed in and returned.

    Parameters
    ----------
    nominal : RobotModel
        The nominal model (never the plant).
    gains : ObserverGains
        Gains and the torque-residual cut-off.
    network : TorqueNetwork or None
        Torque network (NHVSO, ANHVSO); ignored by VSO and HVSO.
    """

    nominal: object
    gains: ObserverGains = field(default_factory=ObserverGains)
    network: TorqueNetwork | None = None
    name: str = "observer"

    _kind = KIND_HIGHER_ORDER
    _uses_network = False
    _uses_fuzzy = False

    def __post_init__(self) -> None:
        if not isinstance(self.gains, ObserverGains):
            raise bad("gains", "an ObserverGains", type(self.gains).__name__)
        if self.network is not None and not isinstance(self.network, TorqueNetwork):
            raise bad("network", "a TorqueNetwork or None", type(self.network).__name__)
        n = self.nominal.n_joints
        if self.network is not None and self.network.n_joints != n:
            raise bad("network", f"a network for {n} joints", self.network.n_joints)
        use_nn = self._uses_network and self.network is not None
        net = (self.network if use_nn else TorqueNetwork.zeros(n)).arrays()
        object.__setattr__(self, "_use_nn", use_nn)
        object.__setattr__(self, "_net", net)
        object.__setattr__(self, "_fz", table1_anhvso().compiled())
        object.__setattr__(self, "_gv", self._gain_vector())

    # -- subclasses -------------------------------------------------------------------
    def _injection_gains(self) -> tuple[float, float, float, float]:
        """``(mu1, mu2, mu3, mu7)`` in the kernel's convention."""
        raise NotImplementedError

    def _gain_vector(self) -> np.ndarray:
        g = self.gains
        mu1, mu2, mu3, mu7 = self._injection_gains()
        return np.array([mu1, mu2, mu3, mu7, g.psi, g.fuzzy_e_scale, g.fuzzy_e_dot_scale,
                         g.boundary_layer, g.residual_cutoff, g.rest_hold_speed])

    # -- protocol ---------------------------------------------------------------------
    def init(self, y0: np.ndarray, dt: float) -> ObserverState:
        """Initial state from the first measurement (velocity and disturbance zero).

        Parameters
        ----------
        y0 : ndarray of shape (n_runs, n_joints)
            First measured position, rad.
        dt : float
            Sample period, s.
        """
        self.gains.check_step(dt)
        y0 = np.ascontiguousarray(y0, dtype=float)
        n = self.nominal.n_joints
        if y0.ndim != 2 or y0.shape[1] != n:
            raise bad("y0", f"an array of shape (n_runs, {n})", y0.shape)
        N = y0.shape[0]
        mass = np.empty((N, n, n))
        _mass_batch(self.nominal.params, y0, mass)
        zeros = lambda: np.zeros((N, n))  # noqa: E731
        return ObserverState(y0.copy(), zeros(), zeros(), zeros(), mass, zeros(), zeros(),
                             zeros(), np.ones((N, n)), np.zeros(N), zeros(), zeros())

    def output(self, state: ObserverState, y: np.ndarray) -> ObserverOutput:
        """Estimates and residuals at this tick (formed before :meth:`step`).

        Parameters
        ----------
        state : ObserverState
        y : ndarray of shape (n_runs, n_joints)
            Measured position at this tick, rad.

        Returns
        -------
        ObserverOutput
            ``position_residual = y - x1`` (Eq. 22), ``torque_residual`` the momentum
            residual (Eq. 2-6), ``fault`` the fault estimate (Eq. 9/12/17/21).
        """
        return ObserverOutput(state.x1.copy(), state.x2.copy(), state.theta.copy(),
                              np.asarray(y, dtype=float) - state.x1, state.r_out.copy(),
                              state.tau_nn.copy())

    def step(self, state: ObserverState, y: np.ndarray, tau: np.ndarray, dt: float
             ) -> ObserverState:
        """State at the next tick.

        Parameters
        ----------
        state : ObserverState
        y : ndarray of shape (n_runs, n_joints)
            Measured position at this tick, rad.
        tau : ndarray of shape (n_runs, n_joints)
            Torque the observer reads at this tick (held over the period), N*m.
        dt : float
            Sample period, s.
        """
        s = ObserverState(*(np.array(a, dtype=float, copy=True) for a in state))
        kernel = _step_batch if use_parallel(s.x1.shape[0]) else _step_serial
        kernel(self._kind, self._use_nn, self._uses_fuzzy, self._gv, self.nominal.params,
                    self._net, self._fz, *s, np.ascontiguousarray(y, dtype=float),
                    np.ascontiguousarray(tau, dtype=float), float(dt))
        return s

    def compiled_tick(self, dt: float) -> CompiledObserver:
        """:meth:`output` and :meth:`step` compiled (:class:`~robofdc.sim.CompiledObserver`)."""
        return CompiledObserver(_output_row, _step_row, (
            self._kind, self._use_nn, self._uses_fuzzy, self._gv, self.nominal.params,
            self._net, self._fz, float(dt)))

    def run(self, y: np.ndarray, tau: np.ndarray, dt: float) -> ObserverOutput:
        """Compiled time loop over recorded series (equals init/output/step; tested).

        Parameters
        ----------
        y : ndarray of shape (n_runs, n_steps, n_joints)
            Measured position, rad.
        tau : ndarray of shape (n_runs, n_steps, n_joints)
            Torque the observer reads, N*m.
        dt : float
            Sample period, s.

        Returns
        -------
        ObserverOutput
            Arrays of shape (n_runs, n_steps, n_joints); entry ``k`` is formed before the
            step with ``tau[:, k]``, as in the closed loop.
        """
        y = np.ascontiguousarray(y, dtype=float)
        tau = np.ascontiguousarray(tau, dtype=float)
        if y.ndim != 3 or y.shape != tau.shape or y.shape[2] != self.nominal.n_joints:
            raise bad("y, tau", f"arrays of equal shape (n_runs, n_steps, {self.nominal.n_joints})",
                      (y.shape, tau.shape))
        if y.shape[1] == 0:
            raise bad("y", "at least one step", y.shape)
        s = self.init(y[:, 0], dt)
        outs = [np.empty(y.shape) for _ in ObserverOutput._fields]
        _run_batch(self._kind, self._use_nn, self._uses_fuzzy, self._gv, self.nominal.params,
                   self._net, self._fz, *s, y, tau, float(dt), *outs)
        return ObserverOutput(*outs)
