"""Study: the torque network over the reference family, fault-free residual on unseen motions.

Not a timing benchmark (not in ``bench/run.py``'s suites): it measures what
``[diagnosis] nn_train_runs`` and ``nn_train_samples`` should be. The network is trained
on ``--runs`` fault-free closed-loop runs of the default scenario, each on its own
reference drawn from the ``[trajectory]`` family (seed 1234), thinned to every
``--stride``-th tick; NHVSO and ANHVSO built on it then run on 8 other fault-free runs
on other draws (seed 999), and the torque residual after 0.3 s is printed per joint (rms
and 99th percentile of its magnitude, N*m) beside the training CPU time. The actuator
fault the diagnosis must see is 0.2 N*m.

Usage::

    python bench/network_family.py --runs 256 --stride 64 [--hidden 32] [--iters 3000]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from robofdc.control import baseline_controller
from robofdc.faults import FaultSpec
from robofdc.observers import observer_bank, train_torque_network
from robofdc.scenario import Scenario, build_models
from robofdc.sim import simulate_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=256, help="fault-free training runs")
    ap.add_argument("--stride", type=int, default=64, help="keep every k-th tick")
    ap.add_argument("--hidden", type=int, default=32, help="hidden neurons")
    ap.add_argument("--iters", type=int, default=3000, help="L-BFGS iterations")
    ap.add_argument("--test-runs", type=int, default=8, help="unseen fault-free runs")
    a = ap.parse_args()
    sc = Scenario()
    plant, nominal = build_models(sc)
    ctl = baseline_controller(sc, nominal)

    def sim(n, seed):
        return simulate_scenario(sc, [FaultSpec(kind="none", onset_s=0.0)] * n, seed, plant,
                                 ctl, references=sc.trajectory.draw(seed, n))

    tr, te = sim(a.runs, 1234), sim(a.test_runs, 999)
    dt = sc.simulation.dt
    t = time.process_time()
    net = train_torque_network(nominal, tr.y, tr.tau_meas, dt, hidden=a.hidden,
                               max_iter=a.iters, stride=a.stride)
    print(f"runs {a.runs}, stride {a.stride}, hidden {a.hidden}, iterations {a.iters}: "
          f"training CPU {time.process_time() - t:.0f} s (load {os.getloadavg()[0]:.1f})")
    skip = int(round(0.3 / dt))
    for name in ("NHVSO", "ANHVSO"):
        r = observer_bank(nominal, net)[name].run(te.y, te.tau_meas, dt).torque_residual[:, skip:]
        rms = np.sqrt((r ** 2).mean(axis=(0, 1)))
        p99 = np.percentile(np.abs(r), 99, axis=(0, 1))
        print(f"{name:7s} torque residual rms {np.round(rms, 3)} N*m, p99 {np.round(p99, 3)} N*m")


if __name__ == "__main__":
    main()
