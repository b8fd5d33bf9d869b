"""Benchmark: robofdc's Mamdani engine against scikit-fuzzy on paper Tables 1 and 2.

Times, per evaluation (median over repeats, compilation excluded):

* scikit-fuzzy: ``ControlSystemSimulation`` in scalar mode, one ``compute()`` per
  new input pair (as a control loop would call it), a few evaluations only;
* ``evaluate_scalar`` called from an ``njit`` loop (no Python dispatch), the way
  observer and controller kernels call it;
* ``evaluate_batch`` on 6000 input pairs (1000 robots x 6 joints);
* the scalar loop with the centroid summed over the output grid (``ordered`` forced
  to 0), the baseline of the prefix-sum path (``fuzzy_<table>_prefix_speedup``).

Run ``python bench/bench_fuzzy.py`` (or ``bench/run.py --only bench_fuzzy``);
``run(report, quick=False)`` prints the figures and adds them to ``report``. The
target is a speed-up of at least 10,000 (about 2 us or less per evaluation against
about 20 ms).
"""

from __future__ import annotations

import time
import warnings

import numba
import numpy as np

from robofdc.fuzzy import FuzzySystem, evaluate_batch, evaluate_scalar, table1_anhvso, table2_pd
from robofdc.fuzzy.system import to_skfuzzy

N_BATCH = 6000  # 1000 robots x 6 joints
N_SKFUZZY = 15  # scikit-fuzzy takes about 20 ms per evaluation
N_REPEATS = 25
SEED = 20240501


@numba.njit(cache=True)
def _scalar_loop(fz, e, e_dot):
    acc = 0.0
    for n in range(e.shape[0]):
        acc += evaluate_scalar(fz, e[n], e_dot[n])
    return acc


def _inputs(system: FuzzySystem, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(*system.e.universe, n), rng.uniform(*system.e_dot.universe, n)


def time_skfuzzy(system: FuzzySystem, n: int = N_SKFUZZY, seed: int = SEED) -> float:
    """Median seconds per scikit-fuzzy evaluation (scalar mode, fresh inputs)."""
    from skfuzzy import control as ctrl

    sim = ctrl.ControlSystemSimulation(to_skfuzzy(system))
    e, e_dot = _inputs(system, n + 1, np.random.default_rng(seed))
    times = []
    with warnings.catch_warnings():
        # scikit-fuzzy 0.5 calls np.maximum(a, b, out) positionally (NumPy 2 warns).
        warnings.simplefilter("ignore", DeprecationWarning)
        for k in range(n + 1):
            t0 = time.perf_counter()
            sim.input["e"] = float(e[k])
            sim.input["e_dot"] = float(e_dot[k])
            sim.compute()
            _ = sim.output["out"]
            if k:  # the first call builds scikit-fuzzy's rule order
                times.append(time.perf_counter() - t0)
    return float(np.median(times))


def time_engine(
    system: FuzzySystem, n: int = N_BATCH, repeats: int = N_REPEATS, seed: int = SEED, fz=None
) -> tuple[float, float]:
    """Median seconds per evaluation: (scalar from an njit loop, batch call); ``fz``
    overrides the system's compiled arrays."""
    fz = system.compiled() if fz is None else fz
    e, e_dot = _inputs(system, n, np.random.default_rng(seed))
    out = np.empty(n)
    _scalar_loop(fz, e, e_dot)  # compile
    evaluate_batch(fz, e, e_dot, out)
    t_scalar, t_batch = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _scalar_loop(fz, e, e_dot)
        t_scalar.append((time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        evaluate_batch(fz, e, e_dot, out)
        t_batch.append((time.perf_counter() - t0) / n)
    return float(np.median(t_scalar)), float(np.median(t_batch))


def run(report: dict, quick: bool = False) -> dict:
    """Benchmark both tables, print the figures and add them to ``report``.

    Adds ``fuzzy_skfuzzy_eval_s``, ``fuzzy_eval_s`` (scalar from njit) and
    ``fuzzy_speedup`` (their ratio) for the table with the smaller speed-up, plus
    ``fuzzy_batch_eval_s`` and per-table entries ``fuzzy_<table>_*``. Seconds per
    evaluation, medians. Without scikit-fuzzy (or its networkx dependency) the
    scikit-fuzzy entries and speed-ups are None.

    Parameters
    ----------
    report : dict
        Updated in place.
    quick : bool, optional
        Fewer repeats and scikit-fuzzy evaluations (smoke run).

    Returns
    -------
    dict
        ``report``.
    """
    n_sk, repeats = (3, 5) if quick else (N_SKFUZZY, N_REPEATS)
    try:
        import skfuzzy.control  # noqa: F401
    except ImportError as exc:
        print(f"  scikit-fuzzy unavailable ({exc}): engine timings only")
        n_sk = 0
    print(f"  n_points = {table1_anhvso().n_points}, batch = {N_BATCH}, medians per evaluation")
    print(
        f"  {'table':<8}{'skfuzzy':>12}{'njit scalar':>14}{'batch':>12}"
        f"{'scalar x':>12}{'batch x':>12}"
    )
    worst = None
    for name, factory in (("table1", table1_anhvso), ("table2", table2_pd)):
        system = factory()
        t_scalar, t_batch = time_engine(system, repeats=repeats)
        t_sk = time_skfuzzy(system, n=n_sk) if n_sk else None
        speedup = t_sk / t_scalar if t_sk else None
        report[f"fuzzy_{name}_skfuzzy_eval_s"] = t_sk
        report[f"fuzzy_{name}_eval_s"] = t_scalar
        report[f"fuzzy_{name}_batch_eval_s"] = t_batch
        report[f"fuzzy_{name}_speedup"] = speedup
        # the same engine summing the centroid over the grid (the path of systems
        # whose sets are not ordered): the prefix-sum path's baseline
        grid = system.compiled()._replace(ordered=np.array([0], dtype=np.int64))
        t_grid, _ = time_engine(system, repeats=repeats, fz=grid)
        report[f"fuzzy_{name}_grid_eval_s"] = t_grid
        report[f"fuzzy_{name}_prefix_speedup"] = t_grid / t_scalar
        print(f"  {name:<8}centroid over the grid {t_grid * 1e6:.3f} us: prefix sums "
              f"{t_grid / t_scalar:.2f}x faster")
        sk_txt = f"{t_sk * 1e3:>10.2f}ms" if t_sk else f"{'-':>12}"
        x_txt = f"{speedup:>12.0f}{t_sk / t_batch:>12.0f}" if t_sk else f"{'-':>12}{'-':>12}"
        print(f"  {name:<8}{sk_txt}{t_scalar * 1e6:>12.3f}us{t_batch * 1e6:>10.3f}us{x_txt}")
        key = speedup if speedup is not None else -t_scalar
        if worst is None or key < worst[0]:
            worst = (key, t_sk, t_scalar, speedup, t_batch)
    _, sk, sc, sp, ba = worst
    report.update(fuzzy_skfuzzy_eval_s=sk, fuzzy_eval_s=sc, fuzzy_speedup=sp, fuzzy_batch_eval_s=ba)
    if sp is not None:
        verdict = "meets" if sp >= 1e4 else "MISSES"
        print(f"  smallest speed-up {sp:.0f}x: {verdict} the 10,000x target")
    return report


def main() -> None:
    run({})


if __name__ == "__main__":
    main()
