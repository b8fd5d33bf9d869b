"""Microbenchmark of the PUMA 560 forward dynamics.

    python bench/bench_dynamics.py [--n-robots 1000] [--repeat 15]

Prints the median (over ``--repeat`` timeit repeats) time per robot of

- the numba kernels, called from a compiled loop over ``N`` states (what a simulator
  or observer pays): forward dynamics by CRBA + Cholesky (``forward_dynamics``) and by
  the articulated-body algorithm (``_forward_dynamics_aba``), and the other kernels;
- ``forward_dynamics`` called once from Python (adds Numba's dispatch);
- ``forward_dynamics_batch`` over ``N`` robots on ``numba.get_num_threads()`` threads;
- Pinocchio's ``aba`` called from Python, and roboticstoolbox's ``accel``,

and the ratios to the numba kernel. Timings depend on the machine and its load; the
batch figure needs idle cores.
"""

from __future__ import annotations

import argparse
import time
import timeit

import numba
import numpy as np
import pinocchio as pin

from robofdc import dynamics as dyn
from robofdc.robots import puma560


@numba.njit(cache=True)
def _loop3(kernel, p, a, b, c, out):
    for k in range(a.shape[0]):
        kernel(p, a[k], b[k], c[k], out[k])


@numba.njit(cache=True)
def _loop2(kernel, p, a, b, out):
    for k in range(a.shape[0]):
        kernel(p, a[k], b[k], out[k])


@numba.njit(cache=True)
def _loop1(kernel, p, a, out):
    for k in range(a.shape[0]):
        kernel(p, a[k], out[k])


def median_per_call(fn, calls: int, repeat: int, number: int = 1) -> float:
    """Median seconds per call of ``fn``, which makes ``calls`` calls per run."""
    fn()  # compile / warm up
    times = timeit.repeat(fn, number=number, repeat=repeat)
    return float(np.median(times)) / (number * calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-robots", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    n, repeat = args.n_robots, args.repeat

    robot = puma560()
    p = robot.params
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.q_min, robot.q_max, size=(n, 6))
    qd = rng.uniform(-2.0, 2.0, size=(n, 6))
    tau = rng.uniform(-20.0, 20.0, size=(n, 6))
    out = np.empty((n, 6))
    mm = np.empty((n, 6, 6))

    rows: list[tuple[str, float]] = []
    fd = median_per_call(lambda: _loop3(dyn.forward_dynamics, p, q, qd, tau, out), n, repeat)
    rows.append(("numba forward_dynamics (CRBA+Cholesky), compiled loop", fd))
    rows.append(("numba ABA forward dynamics, compiled loop", median_per_call(
        lambda: _loop3(dyn._forward_dynamics_aba, p, q, qd, tau, out), n, repeat)))
    rows.append(("numba inverse_dynamics, compiled loop", median_per_call(
        lambda: _loop3(dyn.inverse_dynamics, p, q, qd, tau, out), n, repeat)))
    rows.append(("numba mass_matrix, compiled loop", median_per_call(
        lambda: _loop1(dyn.mass_matrix, p, q, mm), n, repeat)))
    rows.append(("numba coriolis_transpose_torque, compiled loop", median_per_call(
        lambda: _loop2(dyn.coriolis_transpose_torque, p, q, qd, out), n, repeat)))
    one = np.empty(6)
    rows.append(("numba forward_dynamics, one call from Python", median_per_call(
        lambda: dyn.forward_dynamics(p, q[0], qd[0], tau[0], one), 1, repeat, number=1000)))
    batch = median_per_call(lambda: dyn.forward_dynamics_batch(p, q, qd, tau, out), n, repeat)
    threads = numba.get_num_threads()
    rows.append((f"numba forward_dynamics_batch, N={n}, {threads} threads", batch))
    # CPU time of all threads per robot: equals the single-thread cost when the threads
    # share nothing, whatever the machine's load does to the wall clock
    cpu0 = time.process_time()
    for _ in range(repeat):
        dyn.forward_dynamics_batch(p, q, qd, tau, out)
    batch_cpu = (time.process_time() - cpu0) / (repeat * n)
    rows.append((f"  same, CPU time of all {threads} threads", batch_cpu))

    model, data = robot.pin_model, robot.pin_model.createData()
    rows.append(("pinocchio aba, one call from Python", median_per_call(
        lambda: pin.aba(model, data, q[0], qd[0], tau[0]), 1, repeat, number=1000)))
    try:
        import roboticstoolbox as rtb
    except ImportError:
        rtb = None
    if rtb is not None:
        rtb_robot = rtb.models.DH.Puma560()
        rows.append(("roboticstoolbox accel, one call", median_per_call(
            lambda: rtb_robot.accel(q[0], qd[0], tau[0]), 1, max(3, repeat // 3), number=20)))

    width = max(len(name) for name, _ in rows)
    print(f"{'median per robot':>{width + 14}}  {'/ numba fd':>10}")
    for name, t in rows:
        print(f"{name:<{width}}  {t * 1e9:10.0f} ns  {t / fd:10.2f}")
    print(f"batch throughput: {1.0 / batch:,.0f} forward dynamics per second")


if __name__ == "__main__":
    main()
