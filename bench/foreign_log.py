"""Study: a saved model on logs that robofdc's simulator did not write.

Not a timing benchmark. The logs come from roboticstoolbox-python's own PUMA 560 under
PD plus gravity control (:func:`robofdc.engines.rtb_loop.simulate_rtb`), following
robofdc's default ``[trajectory]`` reference, with encoder-sized position noise and torque noise of the
default scenario's size. One fault-free run and one run per ``--joints`` with an
actuator fault of ``--magnitude`` N*m from ``--onset`` s. Each log (``t, q1..q6,
tau1..tau6``) goes through ``robofdc diagnose --load-model MODEL --input LOG`` (with
``--calibrate SECONDS``: calibrated on its first seconds, which are not scored); printed
per run: the share of windows before the onset called normal, and after it the share
called actuator on the faulty joint and the share naming that joint at all.

Usage::

    robofdc diagnose --samples 40000 --out D --save-model M.rfdc
    python bench/foreign_log.py M.rfdc [--joints 2,5] [--magnitude 0.2] [--onset 1.5]
                                      [--calibrate 1.5]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from robofdc.cli import main as cli
    from robofdc.engines.rtb_loop import simulate_rtb
    from robofdc.faults import FaultSpec
    from robofdc.io import read_table
    from robofdc.scenario import Scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--joints", default="2,5")
    ap.add_argument("--magnitude", type=float, default=0.2)
    ap.add_argument("--onset", type=float, default=1.5)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--calibrate", type=float, default=None,
                    help="seconds declared fault-free at the start of each log")
    a = ap.parse_args()
    sc = Scenario()
    t = np.arange(sc.simulation.n_steps) * sc.simulation.dt
    pos_std, tau_std = sc.noise.position_std[:6], sc.noise.torque_std[:6]
    joints = [0] + [int(j) for j in a.joints.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        for j in joints:
            fault = (FaultSpec(kind="actuator", joint=(j,), actuator_Nm=a.magnitude,
                               onset_s=a.onset) if j else None)
            cols = simulate_rtb(sc.trajectory, n_steps=t.size, fault=fault, seed=a.seed,
                                position_std=pos_std, torque_std=tau_std)
            log = Path(tmp) / f"log{j}.parquet"
            pq.write_table(pa.table(cols), log)
            out = Path(tmp) / f"pred{j}"
            assert cli(["diagnose", "--load-model", a.model, "--input", str(log),
                        "--out", str(out)]
                       + ([] if a.calibrate is None else ["--calibrate", str(a.calibrate)])) == 0
            p, _ = read_table(out / "predictions.parquet")
            cls, jt = np.asarray(p["class"]), np.asarray(p["joint"])
            scored = ~np.asarray(p["calibration"])
            before = scored & (np.asarray(p["t_end_s"]) <= a.onset + 1e-9)
            after = scored & (np.asarray(p["t_start_s"]) >= a.onset - 1e-9)
            line = f"fault joint {j or '-'}: before onset normal {100 * np.mean(cls[before] == 'normal'):.1f} %"
            if j:
                line += (f"; after onset actuator on joint {j} "
                         f"{100 * np.mean((cls[after] == 'actuator') & (jt[after] == j)):.1f} %, "
                         f"joint {j} named {100 * np.mean(jt[after] == j):.1f} %")
            print(line, flush=True)


if __name__ == "__main__":
    main()
