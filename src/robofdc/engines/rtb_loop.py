"""roboticstoolbox-python's own PUMA 560 in a closed loop robofdc did not write: its logs.

The plant is ``roboticstoolbox.models.DH.Puma560().accel`` (its published dynamics,
friction and motor inertia), integrated by classical RK4 at the control rate; the
controller is PD plus gravity compensation on roboticstoolbox's model::

    tau = M(y) (qdd_ref + wn^2 e + 2 wn e_dot) + g(y),   e = q_ref - y

with ``e_dot`` from the backward difference of ``y`` (no filter, no integral, no
nominal-model mismatch), ``wn`` = 20 rad/s. Nothing of robofdc's plant, integrator,
friction law or controller is used, so a saved model meets another simulator's
fault-free level here. The log is ``robofdc simulate``'s plain schema (``t``,
``q1..q6`` measured, ``tau1..tau6`` measured), read by
``robofdc diagnose --load-model M --input LOG``. Python evaluates ``accel`` four times
a tick: about 900 ticks/s on a shared 2-core machine. roboticstoolbox is imported only when it runs (the
``test`` extra).
"""

from __future__ import annotations

import numpy as np

from robofdc.errors import bad
from robofdc.faults import FaultBatch, FaultSpec
from robofdc.sim.plant import NoiseStream
from robofdc.trajectory import ReferenceBatch, SinusoidTrajectory

__all__ = ["simulate_rtb"]


def simulate_rtb(trajectory: SinusoidTrajectory | ReferenceBatch, *, n_steps: int,
                 dt: float = 1e-3, fault: FaultSpec | None = None, seed: int = 0,
                 position_std: np.ndarray | float = 0.0, torque_std: np.ndarray | float = 0.0,
                 wn: float = 20.0) -> dict[str, np.ndarray]:
    """One closed-loop run of roboticstoolbox's PUMA 560, as log columns.

    Parameters
    ----------
    trajectory : SinusoidTrajectory or ReferenceBatch
        A 6-joint reference, or a batch of one run.
    n_steps : int
        Recorded ticks ``t_k = k dt``; the run starts on its reference.
    dt : float, default 1e-3
        Control period and RK4 step, s.
    fault : FaultSpec, optional
        From ``onset_s`` on, its actuator torque is added to the command the plant
        receives (the log records the command) and its sensor offset to the measured
        position.
    seed : int
        Seed of the measurement noise (robofdc's noise streams).
    position_std, torque_std : float or ndarray of shape (6,)
        Measurement-noise std, rad and N*m.
    wn : float, default 20
        Bandwidth of the PD gains, rad/s.

    Returns
    -------
    dict of str -> ndarray of shape (n_steps,)
        ``t`` (s), ``q1..q6`` (measured, rad), ``tau1..tau6`` (measured command, N*m).
    """
    import roboticstoolbox as rtb

    n = 6
    refs = (ReferenceBatch.fixed(trajectory, 1) if isinstance(trajectory, SinusoidTrajectory)
            else trajectory)
    if not isinstance(refs, ReferenceBatch) or refs.n_runs != 1 or refs.base.n_joints != n:
        raise bad("trajectory", "a 6-joint SinusoidTrajectory or ReferenceBatch of 1 run",
                  type(trajectory).__name__)
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 2:
        raise bad("n_steps", "an integer >= 2", n_steps)
    robot = rtb.models.DH.Puma560()
    t = np.arange(n_steps) * dt
    ref = refs.evaluate(t)
    rq, rqd, rqdd = ref.q[0], ref.qd[0], ref.qdd[0]
    faults = FaultBatch.from_specs([fault or FaultSpec(kind="none")], n)
    actuator, sensor, onset = faults.actuator[0], faults.sensor[0], faults.onset[0]
    pos_noise = NoiseStream(seed, 1, n, np.broadcast_to(position_std, (n,)).astype(float),
                            stream=0)
    tq_noise = NoiseStream(seed, 1, n, np.broadcast_to(torque_std, (n,)).astype(float),
                           stream=1)
    q, qd = rq[0].copy(), rqd[0].copy()
    ys, taus = np.empty((n_steps, n)), np.empty((n_steps, n))
    for k in range(n_steps):
        on = t[k] >= onset
        y = q + (sensor if on else 0.0) + pos_noise.next()[0]
        ys[k] = y
        v = (y - ys[k - 1]) / dt if k else rqd[0]
        e, ed = rq[k] - y, rqd[k] - v
        tau = robot.inertia(y) @ (rqdd[k] + wn * wn * e + 2 * wn * ed) + robot.gravload(y)
        taus[k] = tau + tq_noise.next()[0]
        u = tau + (actuator if on else 0.0)

        def acc(qq, vv, u=u):
            return robot.accel(qq, vv, u)
        k1q, k1v = qd, acc(q, qd)
        k2q, k2v = qd + 0.5 * dt * k1v, acc(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
        k3q, k3v = qd + 0.5 * dt * k2v, acc(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
        k4q, k4v = qd + dt * k3v, acc(q + dt * k3q, qd + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if not np.all(np.isfinite(q)):
            raise bad("trajectory", "a reference this loop follows stably",
                      f"diverged at t = {t[k]:g} s")
    return {"t": t, **{f"q{i + 1}": ys[:, i] for i in range(n)},
            **{f"tau{i + 1}": taus[:, i] for i in range(n)}}
