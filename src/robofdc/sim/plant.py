"""The simulated plant: fault injection, measurement and integration between ticks.

The plant is integrated with one classical fourth-order Runge-Kutta step per control
period (``substeps`` steps if asked) with the commanded torque held constant: the
sample-and-hold structure of a digital controller, which the discrete observers and
controllers assume. Why RK4 at the control period: the fastest closed-loop modes
(error bandwidth tens of rad/s, viscous friction / inertia ratios of a few 1/s) are
slow against 1 kHz, so RK4's local error ``O((w dt)^5)`` is far below the measurement
noise (``tests/sim/test_plant.py`` checks it against SciPy's DOP853 at tight
tolerance); an implicit scheme would only pay off for stiff dynamics, which this
plant does not have.

Friction follows the robot's ``friction_law`` (:mod:`robofdc.friction`). Under the
default ``"stick-slip"`` law a joint at rest is held by static friction up to its
breakaway torque and the step is cut where a joint comes to rest, so the
discontinuity costs no accuracy: on the default closed loop, one step per period
agrees with 32 sub-steps to 6e-10 rad with the same rest intervals
(``tests/sim/test_friction.py``). Under roboticstoolbox's ``"signum"`` law (Coulomb zero
at zero velocity) any explicit scheme resolves the reversals with an O(dt) error: up to
1.1e-4 rad against 32 sub-steps for a few tens of ms after a reversal, where the
velocity creeps within +-1e-2 rad/s instead of resting; ``substeps`` trades time for it
(4 sub-steps: 3e-5 rad).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc import friction as fric


# Per-robot kernels run without numba's reference counting, like robofdc.dynamics:
# inside ``prange`` loops every array view otherwise costs atomic operations that
# the threads contend on. Scratch comes from the caller, one (_S_ROWS, n) block per run.
_kjit = nb.njit(cache=True, _nrt=False)
_S_ROWS = 12
_A1, _A2, _A3, _A4, _QS, _VS, _Q0, _V0, _Q1, _V1, _U, _V2 = range(_S_ROWS)
@_kjit
def _rk4(p, q, qd, u, h, q_out, qd_out, s):
    """One RK4 step of ``qdd = FD(q, qd, u)`` with ``u`` held; ``s`` is scratch."""
    n = q.shape[0]
    a1, a2, a3, a4 = s[_A1], s[_A2], s[_A3], s[_A4]
    qs, vs, v2 = s[_QS], s[_VS], s[_V2]
    dyn.forward_dynamics(p, q, qd, u, a1)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * qd[i]
        vs[i] = qd[i] + 0.5 * h * a1[i]
    dyn.forward_dynamics(p, qs, vs, u, a2)
    for i in range(n):
        v2[i] = vs[i]
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = qd[i] + 0.5 * h * a2[i]
    dyn.forward_dynamics(p, qs, vs, u, a3)
    for i in range(n):
        qd_out[i] = vs[i]  # k3 velocity, kept for the position update
        qs[i] = q[i] + h * vs[i]
        vs[i] = qd[i] + h * a3[i]
    dyn.forward_dynamics(p, qs, vs, u, a4)
    for i in range(n):
        q_out[i] = q[i] + h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * qd_out[i] + vs[i])
        qd_out[i] = qd[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@_kjit
def _plant_row(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch, r):
    s = scratch[r]
    n = q.shape[1]
    u, q0, v0 = s[_U], s[_Q0], s[_V0]
    on = t >= onset[r]
    for i in range(n):
        u[i] = tau[r, i] + (actuator[r, i] if on else 0.0)
        q0[i] = q[r, i]
        v0[i] = qd[r, i]
    q1, v1 = s[_Q1], s[_V1]
    h = dt / substeps
    for _ in range(substeps):
        if fr.law == fric.STICK_SLIP:
            fric.stick_slip_step(p, fr, q0, v0, u, h, q1, v1, s[_S_ROWS:])
        else:
            _rk4(p, q0, v0, u, h, q1, v1, s)
        for i in range(n):
            q0[i] = q1[i]
            v0[i] = v1[i]
    for i in range(n):
        q_out[r, i] = q0[i]
        qd_out[r, i] = v0[i]


def plant_scratch(n_runs: int, n_joints: int) -> np.ndarray:
    """Scratch for :func:`plant_step_batch`, shape (n_runs, rows, n_joints)."""
    return np.empty((n_runs, _S_ROWS + fric.scratch_rows(n_joints), n_joints))


#: Batches smaller than this run serially: thread dispatch costs more than it saves.
PARALLEL_MIN_RUNS = 32


def use_parallel(n_runs: int) -> bool:
    """Whether a batch kernel over ``n_runs`` runs should use numba's threads.

    False for small batches and inside :func:`robofdc.sim.simulate`'s worker threads,
    which set numba's (thread-local) thread count to 1.
    """
    return n_runs >= PARALLEL_MIN_RUNS and nb.get_num_threads() > 1


@nb.njit(cache=True, nogil=True)
def _plant_serial(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch):
    for r in range(q.shape[0]):
        _plant_row(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch, r)


@nb.njit(cache=True, parallel=True, nogil=True)
def _plant_parallel(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch):
    for r in nb.prange(q.shape[0]):
        _plant_row(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch, r)


def plant_step_batch(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out,
                     scratch):
    """Advance every run of a batch by one control period.

    Parameters
    ----------
    p : DynamicsParams
        Plant model (``RobotModel.params``).
    fr : robofdc.friction.PlantFriction
        Its friction law and breakaway torques (``RobotModel.plant_friction``).
    q, qd : ndarray of shape (N, n)
        State at ``t``.
    tau : ndarray of shape (N, n)
        Commanded torque, N*m (held over the period).
    actuator : ndarray of shape (N, n)
        Actuator-fault torque, N*m, added when ``t >= onset`` (N,).
    onset : ndarray of shape (N,)
        Fault onset, s.
    t, dt : float
        Tick time and control period, s.
    substeps : int
        RK4 steps per period.
    q_out, qd_out : ndarray of shape (N, n)
        State at ``t + dt`` (must not alias ``q``, ``qd``).
    scratch : ndarray of shape (N, rows, n)
        From :func:`plant_scratch`.
    """
    kernel = _plant_parallel if use_parallel(q.shape[0]) else _plant_serial
    kernel(p, fr, q, qd, tau, actuator, onset, t, dt, substeps, q_out, qd_out, scratch)


@nb.njit(cache=True, nogil=True)
def measure_row(q, sensor, onset, t, noise, y_out, r):
    """Row ``r`` of :func:`measure_batch` (the compiled loop's per-robot measurement)."""
    on = t >= onset[r]
    for i in range(q.shape[1]):
        y_out[r, i] = q[r, i] + (sensor[r, i] if on else 0.0) + noise[r, i]


@nb.njit(cache=True, nogil=True)
def measure_batch(q, sensor, onset, t, noise, y_out):
    """Measured position ``y = q + sensor fault (t >= onset) + noise``, shape (N, n), rad."""
    for r in range(q.shape[0]):
        measure_row(q, sensor, onset, t, noise, y_out, r)


class NoiseStream:
    """Per-run Gaussian noise drawn in time chunks from per-run generators.

    Run ``r`` draws from ``SeedSequence(seed, spawn_key=(stream, r))``; a chunked draw equals one
    draw of the whole series, so the noise of a run depends only on the seed, its
    index and the std, never on the batch size or the chunk length.

    Parameters
    ----------
    seed : int
    runs : int or ndarray of int
        Number of runs, or the indices of the runs in their batch.
    n_joints : int
    std : ndarray of shape (n_joints,)
        Standard deviation per channel.
    chunk : int
        Steps drawn at a time.
    stream : int
        Which independent stream of each run (0 position, 1 torque, ...).
    """

    def __init__(self, seed: int, runs: int | np.ndarray, n_joints: int, std: np.ndarray,
                 chunk: int = 1024, stream: int = 0):
        runs = np.arange(runs) if np.ndim(runs) == 0 else np.asarray(runs)
        n_runs = runs.shape[0]
        self._rngs = [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream, int(r))))
                      for r in runs]
        self._std = np.asarray(std, dtype=float)
        self._zero = not np.any(self._std > 0)
        self._chunk = chunk
        self._buf = np.zeros((n_runs, chunk, n_joints))
        self._pos = chunk
        self._n = n_joints

    def next(self) -> np.ndarray:
        """Noise of the next step, shape (n_runs, n_joints)."""
        if self._zero:
            return self._buf[:, 0]
        if self._pos == self._chunk:
            self._refill()
        out = self._buf[:, self._pos]
        self._pos += 1
        return out

    def _refill(self) -> None:
        for r, rng in enumerate(self._rngs):
            self._buf[r] = rng.standard_normal((self._chunk, self._n)) * self._std
        self._pos = 0

    def take(self, steps: int) -> np.ndarray:
        """Noise of the next ``steps`` steps, shape (steps, n_runs, n_joints): what as many
        calls of :meth:`next` would return, stacked."""
        out = np.zeros((steps, self._buf.shape[0], self._n))
        if self._zero:
            return out
        done = 0
        while done < steps:
            if self._pos == self._chunk:
                self._refill()
            m = min(steps - done, self._chunk - self._pos)
            out[done:done + m] = self._buf[:, self._pos:self._pos + m].transpose(1, 0, 2)
            self._pos += m
            done += m
        return out
