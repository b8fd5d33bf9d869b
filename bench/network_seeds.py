"""Study: fault-free torque residual of NHVSO and ANHVSO per network training seed.

Not a timing benchmark (not in ``bench/run.py``'s suites): it measures how the torque
network's training settings change the residual the observers leave on fault-free
runs, the check behind the network's defaults (``docs/method.md``, "Network").

For each diagnosis seed it simulates the 16 fault-free training runs that
``robofdc diagnose --seed S`` trains the network on (same noise seeds), trains the
network with the given keyword arguments, runs NHVSO and ANHVSO on 8 other fault-free
runs and prints the torque-residual rms per joint after the 0.8 s warm-up (N*m). An
ANHVSO row far above its NHVSO row is the oscillation that weight decay 1e-4 gave for
seed 2.

Usage::

    python bench/network_seeds.py --seeds 0,1,2 --alpha 1e-3 [--max-iter 3000] [--stride 8]

Each seed costs about a minute of network training on the 2-core machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def residual_rms(seed: int, **train_kw) -> tuple[np.ndarray, np.ndarray, float]:
    """``(NHVSO rms, ANHVSO rms, fit seconds)`` for one diagnosis seed, (6,) N*m each."""
    from robofdc.config import load_scenario
    from robofdc.control import baseline_controller
    from robofdc.diagnosis import DiagnosisSettings
    from robofdc.faults import FaultSpec
    from robofdc.observers import ObserverGains, observer_bank, train_torque_network
    from robofdc.scenario import build_models
    from robofdc.seeds import sub_seed
    from robofdc.sim import run_observer, simulate_scenario

    sc, _ = load_scenario(None)
    plant, nominal = build_models(sc)
    ctrl = baseline_controller(sc, nominal)
    dt = sc.simulation.dt
    warm = DiagnosisSettings().ticks(sc.simulation.rate_hz)[2]
    normal = FaultSpec(kind="none", onset_s=0.0)
    tr = simulate_scenario(sc, [normal] * 16, sub_seed(seed, 4), plant, ctrl)
    t0 = time.perf_counter()
    net = train_torque_network(nominal, tr.y, tr.tau_meas, dt, **train_kw)
    fit_s = time.perf_counter() - t0
    te = simulate_scenario(sc, [normal] * 8, sub_seed(seed, 99), plant, ctrl)
    bank = dict(observer_bank(nominal, net, ObserverGains()))
    out = []
    for name in ("NHVSO", "ANHVSO"):
        r = run_observer(bank[name], te.y, te.tau_meas, dt).torque_residual[:, warm:, :]
        out.append(np.sqrt(np.mean(r ** 2, axis=(0, 1))))
    return out[0], out[1], fit_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2", help="diagnosis seeds, comma-separated")
    ap.add_argument("--alpha", type=float, default=None, help="weight decay (default: library's)")
    ap.add_argument("--max-iter", type=int, default=None)
    ap.add_argument("--stride", type=int, default=None)
    args = ap.parse_args(argv)
    kw = {k: v for k, v in (("alpha", args.alpha), ("max_iter", args.max_iter),
                            ("stride", args.stride)) if v is not None}
    print(f"network settings {kw or 'library defaults'}; torque-residual rms, N*m, joints 1..6")
    for s in (int(x) for x in args.seeds.split(",")):
        nh, an, fit_s = residual_rms(s, **kw)
        print(f"seed {s} (fit {fit_s:.0f} s)  NHVSO  " + " ".join(f"{v:.4f}" for v in nh))
        print(f"{'':>{len(str(s)) + 17}}ANHVSO " + " ".join(f"{v:.4f}" for v in an))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
