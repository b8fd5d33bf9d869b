"""Fault-effect grid of the backstepping family: BVSC, FBVSC, MFBVSC, AMFBVSC (both
readings of Eq. 57-58) over design points and seeds.

For every design point and seed, :func:`robofdc.experiments.control.run_control_experiment`
runs BVSC, FBVSC, MFBVSC and the AMFBVSC with ``[control] adaptation = "disturbance"``
(the default) and again with ``"printed"`` (labelled ``AMFBVSC-p``), under the three
faults on joint 2. Printed per fault: the max and RMS of ``|q_faulty - q_normal|`` on
joints 2 and 3 after the onset (mrad), the largest ``|tau|`` over the evaluation window
per controller (N*m, joints 1-3), and the count of (point, seed) pairs on which
``AMFBVSC < MFBVSC < FBVSC < BVSC`` holds for the max on the faulty joint, with the
smallest ratio of each link of that chain.

Design points (each changes one thing of the default scenario): fault size 0.2 (the
paper's), 1 and 5 N*m; position/torque noise x1 and x3 (x3 with the two settings sized
from the noise scaled with it: ``jump_threshold_rad`` and ``adapt_boundary_rad_s``);
and the paper's "uncertain" nominal model (``[model] source = "scaled"``: no friction,
masses and inertias x1.05) with mass/inertia scale 0.9 and 1.2.

Run ``PYTHONPATH=src python bench/control_grid.py [--seeds 0,1,2] [--duration 3]
[--points base,fault1,...] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

CHAIN = ("AMFBVSC", "MFBVSC", "FBVSC", "BVSC")
SHOWN = ("BVSC", "FBVSC", "MFBVSC", "AMFBVSC", "AMFBVSC-p")
FAULTS = ("actuator", "sensor", "actuator-sensor")


def design_points():
    """name -> (Scenario, ``[control]`` overrides), one change each from the default."""
    from robofdc.scenario import ModelMismatch, NoiseSpec, Scenario
    s = Scenario()
    f, n = s.fault, s.noise
    noise3 = NoiseSpec(position_deg=tuple(3 * x for x in n.position_deg),
                       torque_Nm=tuple(3 * x for x in n.torque_Nm))

    def scaled(k):
        return dataclasses.replace(s, model=ModelMismatch(source="scaled", mass_scale=k,
                                                          inertia_scale=k))
    from robofdc.control.gains import ControlSettings
    c = ControlSettings()
    noisy = {"jump_threshold_rad": 3 * c.jump_threshold_rad,
             "adapt_boundary_rad_s": 3 * c.adapt_boundary_rad_s}
    return {
        "base": (s, {}),
        "fault1": (dataclasses.replace(s, fault=dataclasses.replace(f, actuator_Nm=1.0)), {}),
        "fault5": (dataclasses.replace(s, fault=dataclasses.replace(f, actuator_Nm=5.0)), {}),
        "noise3": (dataclasses.replace(s, noise=noise3), noisy),
        "scaled1.05": (scaled(1.05), {}),
        "scaled0.9": (scaled(0.9), {}),
        "scaled1.2": (scaled(1.2), {}),
    }


def run_point(scenario, overrides: dict, seed: int, duration: float) -> dict:
    """controller label -> fault -> metrics of :func:`run_control_experiment`."""
    from robofdc.control.gains import ControlSettings
    from robofdc.experiments.control import run_control_experiment
    out = run_control_experiment(scenario, ControlSettings(**overrides),
                                 controllers=list(CHAIN[::-1]), duration=duration,
                                 seed=seed)["metrics"]
    printed = run_control_experiment(scenario, ControlSettings(adaptation="printed", **overrides),
                                     controllers=["AMFBVSC"], duration=duration,
                                     seed=seed)["metrics"]
    out["AMFBVSC-p"] = printed["AMFBVSC"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--points", default="all")
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    seeds = [int(x) for x in a.seeds.split(",")]
    points = design_points()
    names = list(points) if a.points == "all" else a.points.split(",")
    results: dict = {}
    t0 = time.time()
    for p in names:
        for seed in seeds:
            m = run_point(*points[p], seed, a.duration)
            results[f"{p}/seed{seed}"] = m
            print(f"# {p} seed {seed} done ({time.time() - t0:.0f} s)", file=sys.stderr)
    for fault in FAULTS:
        print(f"\n## {fault}: max | rms |q_faulty - q_normal| after the onset, mrad "
              "(joint 2, joint 3)")
        print(f"{'point/seed':18s} " + " ".join(f"{c:>23s}" for c in SHOWN))
        holds, links = 0, {c: [] for c in CHAIN[:-1]}
        for key, m in results.items():
            cells = []
            for c in SHOWN:
                mm = m[c][fault]
                mx, rm = mm["max_position_difference_rad"], mm["rms_position_difference_rad"]
                cells.append(f"{1e3 * mx[1]:6.4f}|{1e3 * rm[1]:6.4f} {1e3 * mx[2]:5.3f}")
            print(f"{key:18s} " + " ".join(f"{x:>23s}" for x in cells))
            j = m["AMFBVSC"][fault]["fault_joint"] - 1
            v = [m[c][fault]["max_position_difference_rad"][j] for c in CHAIN]
            holds += all(v[i] < v[i + 1] for i in range(len(v) - 1))
            for i, c in enumerate(CHAIN[:-1]):
                links[c].append(v[i + 1] / v[i])
        print(f"AMFBVSC < MFBVSC < FBVSC < BVSC (max, faulty joint): {holds} of "
              f"{len(results)}; ratio next/this, min..median: " + ", ".join(
                  f"{CHAIN[i + 1]}/{c} {min(r):.2f}..{np.median(r):.2f}"
                  for i, (c, r) in enumerate(links.items())))
    print("\n## largest |tau| over the evaluation window, N*m (joints 1-3), and finite runs")
    for key, m in results.items():
        cells = []
        for c in SHOWN:
            peak = np.max([m[c][f]["max_abs_torque_Nm"][:3] for f in ("normal",) + FAULTS], axis=0)
            fin = all(m[c][f]["finite"] for f in ("normal",) + FAULTS)
            cells.append(f"{c}:" + "/".join(f"{x:.0f}" for x in peak) + ("" if fin else " NONFINITE"))
        print(f"{key:18s} " + "  ".join(cells))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
