"""Control-step latency: one ANHVSO step plus one controller step for a single robot.

``RealTimeLoop.step`` (one compiled call: ANHVSO output, AMFBVSC law, ANHVSO step) is
what a user puts in a 1 kHz loop; its median latency must stay under 50 us (goal
20 us). For comparison, the same tick through the generic batch protocol
(``observer.output`` + ``controller.step`` + ``observer.step`` on (1, n) arrays, as
:func:`robofdc.sim.simulate` does it) and the controller kernel alone. ``quick=True``
(a smoke run) times AMFBVSC only, 5,000 ticks.

``control_experiment_s``: wall time of the command ``robofdc control --out DIR`` (5
controllers x 4 conditions, 3 s each; target 10 s), median of three warm runs; beside
it, in the same run, the experiment in this process with the closed loop compiled
(``control_experiment_inprocess_s``) and with the per-tick Python loop
(``control_experiment_python_loop_s``, the baseline: ``compiled_parts`` switched off),
and their ratio ``control_compiled_loop_speedup``. The smoke run simulates 0.8 s.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _median_us(fn, n: int) -> tuple[float, float]:
    ts = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter_ns()
        fn()
        ts[k] = time.perf_counter_ns() - t0
    return float(np.median(ts) / 1e3), float(np.percentile(ts, 99) / 1e3)


def run(report: dict, quick: bool = False) -> dict:
    from robofdc.control.bvsc import RealTimeLoop
    from robofdc.control.registry import make_controller
    from robofdc.scenario import build_models
    from robofdc.observers import observer_bank
    from robofdc.scenario import Scenario
    from robofdc.trajectory import Reference

    n = 5_000 if quick else 50_000
    s = Scenario()
    _, nominal = build_models(s)
    obs = observer_bank(nominal)["ANHVSO"]
    ref = s.trajectory.evaluate(np.array([0.5]))
    q, qd, qdd = (np.ascontiguousarray(a[0]) for a in ref)
    y = q + 1e-4
    dt = 1e-3
    # each RealTimeLoop compiles its own kernel (seconds): the smoke run times one
    for name in ("AMFBVSC",) if quick else ("AMFBVSC", "BVSC"):
        ctl = make_controller(name, nominal)
        loop = RealTimeLoop(ctl, obs, dt, y, qd)
        for _ in range(200):  # compile and warm up
            loop.step(y, q, qd, qdd)
        med, p99 = _median_us(lambda: loop.step(y, q, qd, qdd), n)
        key = "control_step_latency_us" if name == "AMFBVSC" else f"control_step_latency_{name}_us"
        report[key] = med
        report[key.replace("_us", "_p99_us")] = p99
        print(f"  ANHVSO + {name:<8} RealTimeLoop.step      median {med:7.1f} us  p99 {p99:7.1f} us")

    ctl = make_controller("AMFBVSC", nominal)
    y2 = y[None].copy()
    r1 = Reference(q, qd, qdd)
    cs = ctl.init(y2, r1, dt)
    os_ = obs.init(y2, dt)

    def generic():
        out = obs.output(os_, y2)
        ctl.step(cs, y2, r1, out, dt)
        obs.step(os_, y2, y2, dt)

    for _ in range(50):
        generic()
    med, p99 = _median_us(generic, n // 10)
    report["control_step_latency_generic_protocol_us"] = med
    print(f"  ANHVSO + AMFBVSC  batch protocol (1 run)  median {med:7.1f} us  p99 {p99:7.1f} us")
    report["control_step_latency_goal_us"] = 20.0
    report["control_step_latency_limit_us"] = 50.0
    return control_experiment(report, quick)


def control_experiment(report: dict, quick: bool = False) -> dict:
    """Time ``robofdc control`` and the experiment with the compiled and the Python loop."""
    import robofdc.sim.loop as loop_module
    from robofdc.experiments.control import run_control_experiment
    from robofdc.scenario import Scenario

    scenario = Scenario()
    extra = []
    if quick:  # the shortest run the experiment takes: transient 0.5 s, onset, 0.1 s after
        scenario = dataclasses.replace(scenario, fault=dataclasses.replace(scenario.fault,
                                                                           onset_s=0.6))
        extra = ["--duration", "0.8", "--onset", "0.6"]
    duration = 0.8 if quick else None
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(1 if quick else 4):  # the first compiles and is not counted
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "robofdc", "control", "--out",
                                   f"{tmp}/c{k}", *extra], env=env, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"robofdc control failed: {done.stderr.strip()[-500:]}")
            walls.append(time.perf_counter() - t0)
    wall = float(np.median(walls if quick else walls[1:]))

    def inprocess() -> float:
        t0 = time.perf_counter()
        run_control_experiment(scenario, duration=duration)
        return time.perf_counter() - t0

    inprocess()  # warm
    compiled = inprocess()
    parts = loop_module.compiled_parts
    loop_module.compiled_parts = lambda *a, **k: None
    try:
        python = inprocess()
    finally:
        loop_module.compiled_parts = parts
    report["control_experiment_s"] = wall
    report["control_experiment_inprocess_s"] = compiled
    report["control_experiment_python_loop_s"] = python
    report["control_compiled_loop_speedup"] = python / compiled
    print(f"  robofdc control (5 controllers x 4 conditions): {wall:.1f} s wall (target 10 s); "
          f"in process {compiled:.1f} s compiled loop, {python:.1f} s Python loop "
          f"({python / compiled:.2f}x)")
    return report
