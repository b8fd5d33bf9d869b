"""Study: a saved model on logs that robofdc's simulator did not write.

Not a timing benchmark. The logs come from roboticstoolbox-python's own PUMA 560
(``rtb.models.DH.Puma560().accel``: its published dynamics, friction and motor
inertia), integrated by classical RK4 at the 1 kHz control rate (robofdc's plant takes
substeps with its own kernels), under another controller: PD plus gravity compensation
(``tau = M(q) diag(wn^2) e + M(q) diag(2 wn) e_dot + g(q)`` on roboticstoolbox's model,
wn = 20 rad/s, no integral, no nominal-model mismatch), following robofdc's default
``[trajectory]`` reference, with encoder-sized position noise and torque noise of the
default scenario's size. One fault-free run and one run per ``--joints`` with an
actuator fault of ``--magnitude`` N*m from ``--onset`` s. Each log (``t, q1..q6,
tau1..tau6``) goes through ``robofdc diagnose --load-model MODEL --input LOG``; printed
per run: the share of windows before the onset called normal, and after it the share
called actuator on the faulty joint and the share naming that joint at all.

Usage::

    robofdc diagnose --samples 40000 --out D --save-model M.rfdc
    python bench/foreign_log.py M.rfdc [--joints 2,5] [--magnitude 0.2] [--onset 1.5]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def simulate(robot, ref, t, fault_joint, magnitude, onset, rng, pos_std, tau_std, wn=20.0):
    """RK4 at the control rate on roboticstoolbox's accel, PD + gravity control."""
    dt = t[1] - t[0]
    n = 6
    q, qd = ref.q[0].copy(), ref.qd[0].copy()
    ys, taus = np.empty((t.size, n)), np.empty((t.size, n))
    f = np.zeros(n)
    for k, tk in enumerate(t):
        y = q + rng.normal(scale=pos_std)
        ys[k] = y
        v = (y - ys[k - 1]) / dt if k else ref.qd[0]
        M = robot.inertia(y)
        e, ed = ref.q[k] - y, ref.qd[k] - v
        tau = M @ (ref.qdd[k] + wn * wn * e + 2 * wn * ed) + robot.gravload(y)
        taus[k] = tau + rng.normal(scale=tau_std)
        if fault_joint and tk >= onset:
            f[fault_joint - 1] = magnitude
        u = tau + f  # the actuator adds the fault; the log records the command

        def acc(qq, vv):
            return robot.accel(qq, vv, u)
        k1q, k1v = qd, acc(q, qd)
        k2q, k2v = qd + 0.5 * dt * k1v, acc(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
        k3q, k3v = qd + 0.5 * dt * k2v, acc(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
        k4q, k4v = qd + dt * k3v, acc(q + dt * k3q, qd + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return ys, taus


def main() -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    import roboticstoolbox as rtb

    from robofdc.cli import main as cli
    from robofdc.io import read_table
    from robofdc.scenario import Scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--joints", default="2,5")
    ap.add_argument("--magnitude", type=float, default=0.2)
    ap.add_argument("--onset", type=float, default=1.5)
    ap.add_argument("--seed", type=int, default=11)
    a = ap.parse_args()
    sc = Scenario()
    t = np.arange(sc.simulation.n_steps) * sc.simulation.dt
    ref = sc.trajectory.evaluate(t)
    robot = rtb.models.DH.Puma560()
    rng = np.random.default_rng(a.seed)
    pos_std, tau_std = sc.noise.position_std[:6], sc.noise.torque_std[:6]
    joints = [0] + [int(j) for j in a.joints.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        for j in joints:
            y, tau = simulate(robot, ref, t, j, a.magnitude, a.onset, rng, pos_std, tau_std)
            cols = {"t": t, **{f"q{i + 1}": y[:, i] for i in range(6)},
                    **{f"tau{i + 1}": tau[:, i] for i in range(6)}}
            log = Path(tmp) / f"log{j}.parquet"
            pq.write_table(pa.table(cols), log)
            out = Path(tmp) / f"pred{j}"
            assert cli(["diagnose", "--load-model", a.model, "--input", str(log),
                        "--out", str(out)]) == 0
            p, _ = read_table(out / "predictions.parquet")
            cls, jt = np.asarray(p["class"]), np.asarray(p["joint"])
            before = np.asarray(p["t_end_s"]) <= a.onset + 1e-9
            after = np.asarray(p["t_start_s"]) >= a.onset - 1e-9
            line = f"fault joint {j or '-'}: before onset normal {100 * np.mean(cls[before] == 'normal'):.1f} %"
            if j:
                line += (f"; after onset actuator on joint {j} "
                         f"{100 * np.mean((cls[after] == 'actuator') & (jt[after] == j)):.1f} %, "
                         f"joint {j} named {100 * np.mean(jt[after] == j):.1f} %")
            print(line, flush=True)


if __name__ == "__main__":
    main()
