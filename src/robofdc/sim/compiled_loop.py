"""The closed loop compiled over runs and ticks, for controllers and observers with kernels.

:func:`robofdc.sim.simulate` runs its time loop here whenever the controller and every
observer offer a compiled per-robot tick (``compiled_tick``, returning a
:class:`~robofdc.sim.CompiledController` or :class:`~robofdc.sim.CompiledObserver`):
one compiled call per chunk of :data:`CHUNK` ticks instead of several kernel calls,
array copies and Python dispatch per tick. Each run goes through its ticks in the
order of the control loop of ``docs/architecture.md`` (measurement, observer outputs,
controller, observer steps on ``(y, tau_meas)``, recording, plant step) and calls the
kernels the Python loop calls (the plant's ``_plant_row`` and ``measure_row``, the
hooks' ticks), so its results equal the Python loop's bit for bit
(``tests/sim/test_compiled_loop.py``). The noise is drawn in Python before each chunk
from the runs' own :class:`~robofdc.sim.plant.NoiseStream` generators: the numbers the
Python loop draws, in memory one chunk at a time.

Runs are split over threads, each calling the compiled loop (which releases the GIL)
on its share of the runs, once per chunk: numba's ``prange`` cannot hand the hooks'
nested parameter tuples (a model inside the controller's parameters) to its workers.

Why the loop is generated: a loop taking the hooks' kernels as arguments (or holding
them in a closure) would put the kernels' dispatchers, whose identity changes with
every process, into numba's on-disk cache key, and every process would compile it
again (the reason behind :mod:`robofdc.dynamics`'s batch drivers too). So one loop is
written from one template per set of kernels, naming them as globals, and compiled
under this file's name: cached like any kernel (a first use compiles it, about 10 s).
Numba's cache does not see a change in the kernels it calls: after editing one, delete
the caches (``find src -name "*.nb[ic]" -delete``).
"""

from __future__ import annotations

import hashlib
import inspect
import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numba as nb
import numpy as np

from robofdc.sim.interfaces import CompiledController, CompiledObserver
from robofdc.sim.plant import NoiseStream, _plant_row, measure_row, plant_scratch

__all__ = ["CHUNK", "compiled_parts", "run_chunks"]

#: Ticks per compiled call; ``progress`` is called between chunks, at multiples of it.
CHUNK = 256


def _hook_is_own(obj, methods: Sequence[str]) -> bool:
    """Whether ``obj``'s ``methods`` are those of the class that defines its
    ``compiled_tick``: a subclass overriding ``step`` (say) in Python without a kernel of
    its own must run the Python loop, not its parent's kernel."""
    mro = type(obj).__mro__
    owner = next((i for i, c in enumerate(mro) if "compiled_tick" in vars(c)), None)
    if owner is None:
        return False
    for m in methods:
        where = next((i for i, c in enumerate(mro) if m in vars(c)), None)
        if where is not None and where < owner:
            return False
    return True


def compiled_parts(controller, observers: Mapping[str, object], dt: float,
                   feedback: str | None
                   ) -> tuple[CompiledController, list[CompiledObserver]] | None:
    """The compiled ticks of a loop's controller and observers, or None for the Python loop.

    Parameters
    ----------
    controller : Controller
    observers : mapping of name -> Observer
    dt : float
        Control period, s.
    feedback : str or None
        Name of the feedback observer.

    Returns
    -------
    (CompiledController, list of CompiledObserver) or None
        None unless the controller and every observer offer ``compiled_tick`` (their own,
        not one a subclass's Python ``step`` / ``output`` overrides) and it returns one.
    """
    if not hasattr(controller, "compiled_tick") or not _hook_is_own(controller, ("step",)):
        return None
    ctl = controller.compiled_tick(dt, feedback is not None)
    if not isinstance(ctl, CompiledController):
        return None
    obs = []
    for o in observers.values():
        if not hasattr(o, "compiled_tick") or not _hook_is_own(o, ("output", "step")):
            return None
        c = o.compiled_tick(dt)
        if not isinstance(c, CompiledObserver):
            return None
        obs.append(c)
    return ctl, obs


_TEMPLATE_AT = inspect.currentframe().f_lineno  # so that numba's messages quote the template
_ARGS = """ctl_p, ctl_s, {obs_args}plant_p, fr, q, qd, q_next, qd_next, scratch, sensor,
        actuator, onset, t, ref_q, ref_qd, ref_qdd, pos_noise, tq_noise, k0, k1, dt, substeps,
        record, y, tau, tau_meas, r_q, r_qd, r_y, r_tau, r_tm"""
_LOOP_TEMPLATE = """
def {name}(r0, r1, {args}):
    n = q.shape[1]
    for r in range(r0, r1):
        rr = r if ref_q.shape[0] > 1 else 0
        for k in range(k0, k1):
            c = k - k0
            j = k if record else 0
            tk = t[k]
            measure_row(q, sensor, onset, tk, pos_noise[c], y, r)
            yr = y[r]
{outputs}            ctl_tick(ctl_p, ctl_s, r, yr, {est}, ref_q[rr, k], ref_qd[rr, k],
                     ref_qdd[rr, k], tau[r])
            for i in range(n):
                tau_meas[r, i] = tau[r, i] + tq_noise[c, r, i]
{steps}            for i in range(n):
                r_q[r, j, i] = q[r, i]
                r_qd[r, j, i] = qd[r, i]
                r_y[r, j, i] = y[r, i]
                r_tau[r, j, i] = tau[r, i]
                r_tm[r, j, i] = tau_meas[r, i]
            _plant_row(plant_p, fr, q, qd, tau, actuator, onset, tk, dt, substeps, q_next,
                       qd_next, scratch, r)
            for i in range(n):
                q[r, i] = q_next[r, i]
                qd[r, i] = qd_next[r, i]
"""
_OUTPUT = """            o{i} = (ro{i}[0][r, j], ro{i}[1][r, j], ro{i}[2][r, j], ro{i}[3][r, j],
                  ro{i}[4][r, j], ro{i}[5][r, j])
            obs{i}_output(op{i}, os{i}, r, yr, o{i})
"""
_STEP = """            obs{i}_step(op{i}, os{i}, r, yr, tau_meas[r])
"""
_loops: dict = {}
_loops_lock = threading.Lock()


def _kernel_name(kernel) -> str:
    return f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"


def _loop(ctl: CompiledController, obs: Sequence[CompiledObserver], feedback: int):
    """The compiled loop of these kernels (written on first use)."""
    kernels = [ctl.tick] + [k for o in obs for k in (o.output, o.step)]
    key = (tuple(_kernel_name(k) for k in kernels), feedback)
    with _loops_lock:
        if key not in _loops:
            _loops[key] = _write_loop(ctl, obs, feedback, key)
        return _loops[key]


def _write_loop(ctl, obs, feedback: int, key: tuple):
    """Write the loop of these kernels from the template and compile it (lazily)."""
    # a name of its own per set of kernels: numba's cache index is named after it
    name = f"_loop_{ctl.tick.__name__}_{len(obs)}obs_" + \
        hashlib.sha1(repr(key).encode()).hexdigest()[:12]
    obs_args = "".join(f"op{i}, os{i}, ro{i}, " for i in range(len(obs)))
    source = _LOOP_TEMPLATE.format(
        name=name, args=_ARGS.format(obs_args=obs_args),
        outputs="".join(_OUTPUT.format(i=i) for i in range(len(obs))),
        steps="".join(_STEP.format(i=i) for i in range(len(obs))),
        est=f"o{feedback}" if feedback >= 0 else "(yr, yr, yr, yr, yr, yr)")
    namespace = {"__name__": __name__, "measure_row": measure_row, "_plant_row": _plant_row,
                 "ctl_tick": ctl.tick}
    for i, o in enumerate(obs):
        namespace[f"obs{i}_output"] = o.output
        namespace[f"obs{i}_step"] = o.step
    exec(compile("\n" * _TEMPLATE_AT + source, __file__, "exec"), namespace)
    return nb.njit(cache=True, nogil=True)(namespace[name])


def _writable(state):
    """Contiguous, writable copies of a state's arrays (the loop updates them in place)."""
    arrays = (np.array(a, order="C", copy=True) for a in state)
    return type(state)(*arrays) if hasattr(state, "_fields") else tuple(arrays)


def run_chunks(ctl: CompiledController, obs: Sequence[CompiledObserver], ctl_state,
               obs_states: Sequence, feedback: int, plant, q: np.ndarray, qd: np.ndarray,
               faults, t: np.ndarray, ref, pos_noise: NoiseStream, tq_noise: NoiseStream,
               y0_noise: np.ndarray, dt: float, substeps: int, record: bool, rec: dict,
               obs_rec: Sequence[list], progress: Callable[[int], None] | None,
               threads: int) -> None:
    """Run the loop over every tick of ``t``, filling the records in place.

    Parameters
    ----------
    ctl, obs : CompiledController, sequence of CompiledObserver
        From :func:`compiled_parts`.
    ctl_state, obs_states
        The states ``init`` returned (copied, not changed).
    feedback : int
        Index of the feedback observer in ``obs``, -1 for none.
    plant : RobotModel
    q, qd : ndarray of shape (n_runs, n_joints)
        State at ``t[0]``, rad, rad/s (changed in place).
    faults : FaultBatch
    t : ndarray of shape (n_steps,)
        Tick times, s.
    ref : Reference
        Reference series, each (n_steps, n) shared or (n_runs, n_steps, n) per run.
    pos_noise, tq_noise : NoiseStream
        The runs' position and torque noise; ``pos_noise`` has given tick 0's draw
        already, ``y0_noise``.
    y0_noise : ndarray of shape (n_runs, n_joints)
    dt : float
    substeps : int
    record : bool
        If False, the records hold one tick (the last).
    rec : dict of str -> ndarray of shape (n_runs, T, n_joints)
        ``q, qd, y, tau, tau_meas``.
    obs_rec : sequence of lists of six ndarrays of shape (n_runs, T, n_joints)
        Each observer's outputs, in :class:`~robofdc.sim.ObserverOutput` order.
    progress : callable, optional
        Called with the ticks done at every multiple of :data:`CHUNK`.
    threads : int
        Threads the runs are split over (at most one per run).
    """
    n_runs, n = q.shape
    loop = _loop(ctl, obs, feedback)
    ctl_s = _writable(ctl_state)
    obs_args = []
    for o, st, outs in zip(obs, obs_states, obs_rec):
        obs_args += [o.params, _writable(st), tuple(outs)]
    lead = lambda a: np.ascontiguousarray(a if a.ndim == 3 else a[None])  # noqa: E731
    ref_q, ref_qd, ref_qdd = (lead(np.asarray(a, dtype=float)) for a in ref)
    q_next, qd_next = np.empty_like(q), np.empty_like(qd)
    y, tau, tau_meas = (np.empty((n_runs, n)) for _ in range(3))
    scratch = plant_scratch(n_runs, n)
    fixed = (plant.params, plant.plant_friction, q, qd, q_next, qd_next, scratch,
             np.ascontiguousarray(faults.sensor, dtype=float),
             np.ascontiguousarray(faults.actuator, dtype=float),
             np.ascontiguousarray(faults.onset, dtype=float), t, ref_q, ref_qd, ref_qdd)
    out = (dt, substeps, record, y, tau, tau_meas, rec["q"], rec["qd"], rec["y"], rec["tau"],
           rec["tau_meas"])
    # runs split over threads: the loop releases the GIL and each run writes its own rows
    bounds = np.linspace(0, n_runs, max(1, min(int(threads), n_runs)) + 1).astype(int)
    groups = list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
    pool = ThreadPoolExecutor(len(groups)) if len(groups) > 1 else None
    try:
        for k0 in range(0, t.shape[0], CHUNK):
            k1 = min(k0 + CHUNK, t.shape[0])
            pn = pos_noise.take(k1 - k0 - (k0 == 0))
            if k0 == 0:  # tick 0's position noise was drawn for the first measurement
                pn = np.concatenate([y0_noise[None], pn])
            args = (ctl.params, ctl_s, *obs_args, *fixed, pn, tq_noise.take(k1 - k0), k0, k1,
                    *out)
            if pool is None:
                loop(0, n_runs, *args)
            else:
                for f in [pool.submit(loop, r0, r1, *args) for r0, r1 in groups]:
                    f.result()
            if progress is not None and k1 % CHUNK == 0:
                progress(k1)
    finally:
        if pool is not None:
            pool.shutdown()
