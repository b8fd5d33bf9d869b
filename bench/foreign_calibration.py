"""Study: a saved model on logs of simulators robofdc did not write, with and without
calibration (``docs/models-and-logs.md``, "Calibration on the robot it meets").

Not a timing benchmark. Logs of 6 s, the base reference and two other members of the
reference family (``draw(123, 2)``), each fault-free and with a fault from 4 s on:
0.2 N*m on joint 2, 0.2 N*m on joint 5, 0.015 deg on joint 2 (the paper's sizes).

- ``mujoco``: MuJoCo (:mod:`robofdc.engines.mujoco_loop`), the PUMA 560 with masses and
  inertias +3 %, computed-torque PID (20 rad/s) on the frictionless model;
- ``mujocoB``: MuJoCo with per-link masses (1, 1.04, 0.97, 1.06, 0.95, 1.1) and
  inertias (1.02, 0.96, 1.05, 1, 1.08, 0.9), Coulomb friction x1.15, viscous x1.3,
  computed-torque PID at 12 rad/s (base and first other reference);
- ``rtb``: roboticstoolbox's own PUMA 560 under PD + gravity control
  (:mod:`robofdc.engines.rtb_loop`; actuator faults only).

Each log is diagnosed by ``robofdc diagnose --load-model MODEL --input LOG`` as it is,
with ``--calibrate 2`` and with ``--healthy H`` (H: the fault-free log of the base
reference of the same simulator). Printed per log and mode, over the windows that start
at 2 s or later in every mode: the share before the onset called normal (all of them
for a fault-free log), and the share
of the windows holding the onset with at least 0.1 s of fault (the training's labels)
called the right class on the right joint. A refused calibration prints its reason.

``--spread`` prints instead how far the level of a 2 s stretch strays on the robot the
model was trained on: the median ANHVSO window energy over the first 2 s of 16
fault-free robofdc runs of 6 s (other members of the reference family), per feature,
divided by the model's reference (what ``robofdc.calibration``'s level bands rest on).

Usage::

    robofdc diagnose --samples 40000 --out D --save-model M.rfdc   # or the committed
    python bench/foreign_calibration.py tests/data/foreign/default-40k.rfdc [--out DIR]
    python bench/foreign_calibration.py tests/data/foreign/default-40k.rfdc --spread
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np

DURATION_S, ONSET_S = 6.0, 4.0


def write_logs(out: Path) -> list[Path]:
    """Every log of the study, written under ``out``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from robofdc.control.ctc import ComputedTorquePID
    from robofdc.engines.mujoco import build
    from robofdc.engines.mujoco_loop import simulate_mujoco, write_log
    from robofdc.engines.rtb_loop import simulate_rtb
    from robofdc.faults import FaultSpec
    from robofdc.robots import puma560
    from robofdc.scenario import Scenario
    sc = Scenario()
    n = int(round(DURATION_S / sc.simulation.dt))
    pos_std, tau_std = sc.noise.position_std[:6], sc.noise.torque_std[:6]
    draws = sc.trajectory.draw(123, 2)
    refs = {"base": sc.trajectory, **{f"draw{k}": draws.subset(slice(k, k + 1))
                                      for k in range(2)}}
    faults = {"healthy": None,
              "act2": FaultSpec(kind="actuator", onset_s=ONSET_S, joint=(2,), actuator_Nm=0.2),
              "act5": FaultSpec(kind="actuator", onset_s=ONSET_S, joint=(5,), actuator_Nm=0.2),
              "sen2": FaultSpec(kind="sensor", onset_s=ONSET_S, joint=(2,), sensor_deg=0.015)}
    plants = {"mujoco": (puma560().scaled(mass=1.03, inertia=1.03), 20.0, 7, refs),
              "mujocoB": (puma560().scaled(mass=[1, 1.04, 0.97, 1.06, 0.95, 1.1],
                                           inertia=[1.02, 0.96, 1.05, 1, 1.08, 0.9],
                                           coulomb_friction=1.15, viscous_friction=1.3),
                          12.0, 8, {k: refs[k] for k in ("base", "draw0")})}
    paths = []
    for engine, (plant, bw, seed, rs) in plants.items():
        mj = build(plant)
        for rn, ref in rs.items():
            for fn, fault in faults.items():
                ctl = ComputedTorquePID(mj.robot.scaled(friction=False), bandwidth_rad_s=bw)
                res = simulate_mujoco(mj, ctl, ref, n_steps=n, fault=fault, seed=seed,
                                      position_std=pos_std, torque_std=tau_std)
                paths.append(out / f"{engine}_{rn}_{fn}.parquet")
                write_log(paths[-1], res, mj)
    for rn, ref in refs.items():
        for fn, fault in faults.items():
            if fault is not None and fault.kind == "sensor":
                continue
            cols = simulate_rtb(ref, n_steps=n, fault=fault, seed=11, position_std=pos_std,
                                torque_std=tau_std)
            paths.append(out / f"rtb_{rn}_{fn}.parquet")
            pq.write_table(pa.table(cols), paths[-1])
    return paths


def score(model: str, log: Path, extra: list[str]) -> str:
    """One cell: normal share before the onset, and right class and joint at it."""
    from robofdc.cli import main
    from robofdc.io import read_table
    _, _, fault = log.stem.split("_")
    with tempfile.TemporaryDirectory() as tmp:
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = main(["diagnose", "--load-model", model, "--input", str(log), "--out", tmp,
                       *extra])
        if rc != 0:
            return "refused: " + err.getvalue().strip().split("got ")[-1][:48]
        p, _ = read_table(Path(tmp) / "predictions.parquet")
    cls, jt = np.asarray(p["class"]), np.asarray(p["joint"])
    ts, te = np.asarray(p["t_start_s"]), np.asarray(p["t_end_s"])
    scored = ts >= 2.0 - 1e-9  # the same windows in every mode: after a 2 s stretch
    before = scored & (te <= ONSET_S + 1e-9) if fault != "healthy" else scored
    cell = f"{100 * np.mean(cls[before] == 'normal'):.1f}"
    if fault != "healthy":
        kind, j = ("actuator" if fault.startswith("act") else "sensor"), int(fault[3:])
        at = scored & (ts < ONSET_S) & (te - ONSET_S >= 0.1 - 1e-9)
        cell += f" / {100 * np.mean((cls[at] == kind) & (jt[at] == j)):.1f}"
    return cell


def spread(model_path: str, runs: int = 16) -> None:
    """The stretch-median / reference ratios on fault-free runs of the training robot."""
    from dataclasses import replace

    from robofdc.calibration import stretch_energies
    from robofdc.control import baseline_controller
    from robofdc.faults import FaultSpec
    from robofdc.persist import load_model
    from robofdc.scenario import Scenario, build_models
    from robofdc.sim import simulate_scenario
    model = load_model(model_path)
    sc = Scenario()
    sc = replace(sc, simulation=replace(sc.simulation, duration_s=DURATION_S))
    plant, _ = build_models(sc)
    nominal = next(iter(model.observers.values())).nominal
    res = simulate_scenario(sc, [FaultSpec(kind="none")] * runs, 5, plant,
                            baseline_controller(sc, nominal),
                            references=sc.trajectory.draw(77, runs))
    k = int(round(2.0 / sc.simulation.dt))
    ratio = np.array([np.median(stretch_energies(model, "ANHVSO", [(res.y[r, :k],
                                                                    res.tau_meas[r, :k])]),
                                axis=0) / model.reference["ANHVSO"] for r in range(runs)])
    n = ratio.shape[1] // 2
    for name, block in (("position", ratio[:, :n]), ("torque", ratio[:, n:])):
        print(f"{name} features: stretch median / reference in [{block.min():.2f}, "
              f"{block.max():.2f}], 5-95 % [{np.percentile(block, 5):.2f}, "
              f"{np.percentile(block, 95):.2f}] ({runs} runs x {n} features)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--out", type=Path, default=None, help="keep the logs here")
    ap.add_argument("--spread", action="store_true", help="the level spread only")
    a = ap.parse_args()
    if a.spread:
        spread(a.model)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = a.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        logs = write_logs(out)
        print("| log | as it is | --calibrate 2 | --healthy (base, fault-free) |")
        print("|---|---|---|---|")
        for log in logs:
            engine = log.stem.split("_")[0]
            healthy = out / f"{engine}_base_healthy.parquet"
            cells = [score(a.model, log, []), score(a.model, log, ["--calibrate", "2"]),
                     "(itself)" if log == healthy else
                     score(a.model, log, ["--healthy", str(healthy)])]
            print(f"| {log.stem} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
