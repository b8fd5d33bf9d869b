"""The closed-loop batch simulator and the offline observer loop."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numba as nb
import numpy as np

from robofdc.errors import bad
from robofdc.faults import FaultBatch
from robofdc.robots import RobotModel
from robofdc.sim.compiled_loop import compiled_parts, run_chunks
from robofdc.sim.interfaces import Controller, Observer, ObserverOutput
from robofdc.sim.plant import NoiseStream, measure_batch, plant_scratch, plant_step_batch
from robofdc.trajectory import FourierTrajectory, Reference, ReferenceBatch, SinusoidTrajectory

#: Fewest runs worth a worker thread of their own in :func:`simulate`.
_MIN_RUNS_PER_THREAD = 8
#: Fields of a SimResult with one entry per run (leading axis n_runs).
_PER_RUN_FIELDS = ("q", "qd", "y", "tau", "tau_meas", "q_ref", "fault_class", "fault_joint")


class SimResult(NamedTuple):
    """Recorded closed-loop runs; every series is sampled at the control ticks.

    Attributes
    ----------
    t : ndarray of shape (n_steps,)
        Tick times, s.
    q, qd : ndarray of shape (n_runs, n_steps, n_joints)
        True joint position (rad) and velocity (rad/s).
    y : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position (sensor fault and noise included), rad.
    tau : ndarray of shape (n_runs, n_steps, n_joints)
        Commanded torque, N*m (the plant also receives the actuator fault).
    tau_meas : ndarray of shape (n_runs, n_steps, n_joints)
        Torque as the observers read it (commanded + measurement noise), N*m.
    q_ref : ndarray of shape (n_runs, n_steps, n_joints)
        Reference position of each run, rad (whatever reference was given; when every
        run follows one :class:`~robofdc.trajectory.SinusoidTrajectory`, a read-only
        broadcast view of the one series).
    fault_class, fault_joint : ndarray of shape (n_runs, n_steps), int8
        Labels (see :mod:`robofdc.faults`).
    observers : dict of str -> ObserverOutput
        Each observer's outputs, arrays of shape (n_runs, n_steps, n_joints).
    references : ReferenceBatch
        The reference each run followed (its parameters; for one shared trajectory
        :meth:`ReferenceBatch.fixed <robofdc.trajectory.ReferenceBatch.fixed>`).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    y: np.ndarray
    tau: np.ndarray
    tau_meas: np.ndarray
    q_ref: np.ndarray
    fault_class: np.ndarray
    fault_joint: np.ndarray
    observers: dict
    references: ReferenceBatch | None = None

    def select(self, index: slice | np.ndarray) -> SimResult:
        """The runs ``index`` (a slice or integer indices) of every per-run field."""
        if not isinstance(index, slice):
            index = np.asarray(index, dtype=np.int64).reshape(-1)
        return self._replace(
            **{f: getattr(self, f)[index] for f in _PER_RUN_FIELDS},
            observers={name: ObserverOutput(*(a[index] for a in out))
                       for name, out in self.observers.items()},
            references=None if self.references is None else self.references.subset(index))


def simulate(plant: RobotModel, controller: Controller,
             trajectory: SinusoidTrajectory | ReferenceBatch, faults: FaultBatch, *,
             dt: float, n_steps: int, seed: int, position_std: np.ndarray, torque_std: np.ndarray,
             observers: Mapping[str, Observer] | None = None, feedback: str | None = None,
             substeps: int = 1, record: bool = True,
             progress: Callable[[int], None] | None = None,
             threads: int | None = None) -> SimResult:
    """Simulate a batch of closed-loop runs.

    Every run starts on its reference (``q = q_ref(0)``, ``qd = qd_ref(0)``); run ``r``
    gets fault row ``r`` of ``faults``, reference ``r`` of a ``ReferenceBatch`` and
    noise from its own generator (see :class:`~robofdc.sim.plant.NoiseStream`), so the
    result does not depend on how runs are batched or split over threads.

    When the controller and every observer offer a compiled tick (``compiled_tick``:
    the BVSC family, the VSC, the computed-torque baseline, the sliding-mode
    observers; see :class:`~robofdc.sim.CompiledController`), the whole loop runs
    compiled (``robofdc.sim.compiled_loop``), in chunks of 256 ticks; otherwise, tick
    by tick in Python through the protocol methods. Both give the same result, bit
    for bit.

    Parameters
    ----------
    plant : RobotModel
        The simulated robot (the *true* model).
    controller : Controller
        Uses its own (nominal) model.
    trajectory : SinusoidTrajectory, FourierTrajectory or ReferenceBatch
        Reference: one common to every run, or one per run (``n_runs`` of them; the
        controller receives references of shape (n_runs, n_joints)).
    faults : FaultBatch
        One row per run; its length sets ``n_runs``.
    dt : float
        Control period, s.
    n_steps : int
        Recorded ticks ``t_k = k dt``, ``k = 0 .. n_steps - 1``.
    seed : int
        Seed of the measurement noise.
    position_std, torque_std : ndarray of shape (n_joints,)
        Measurement-noise std, rad and N*m.
    observers : mapping of name -> Observer, optional
        Run in the loop on ``(y, tau_meas)``.
    feedback : str, optional
        Name of the observer whose output the controller receives (``est``).
    substeps : int
        RK4 steps per control period.
    record : bool
        If False, only the final tick is kept in the arrays (for benchmarks).
    progress : callable, optional
        Called with the number of ticks done, every 256 ticks.
    threads : int, optional
        Threads the runs are split over (default: numba's thread count). Each thread
        runs the time loop over its share of the runs with single-threaded kernels
        (the compiled loop: at most one thread per run, one synchronisation per chunk;
        the Python loop: at least 8 runs per thread, one synchronisation per batch)
        instead of one synchronisation per kernel call per tick, which on a loaded
        machine costs more than the work (measured: ``bench/bench_loop.py``). Results
        do not depend on it.

    Returns
    -------
    SimResult
    """
    n_threads = nb.get_num_threads() if threads is None else int(threads)
    n_runs = faults.n_runs
    per_run = isinstance(trajectory, ReferenceBatch)
    if per_run and trajectory.n_runs != n_runs:
        raise bad("trajectory", f"a ReferenceBatch of {n_runs} runs (one per fault row)",
                  trajectory.n_runs)
    if not per_run and not isinstance(trajectory, (SinusoidTrajectory, FourierTrajectory)):
        raise bad("trajectory", "a SinusoidTrajectory, FourierTrajectory or ReferenceBatch",
                  type(trajectory).__name__)
    # a Fourier reference has no per-run sinusoid parameters to record
    references = (trajectory if per_run else None if isinstance(trajectory, FourierTrajectory)
                  else ReferenceBatch.fixed(trajectory, n_runs))
    if feedback is not None and feedback not in (observers or {}):
        raise KeyError(f"feedback observer {feedback!r} not among {list(observers or {})}")
    parts = compiled_parts(controller, dict(observers or {}), dt, feedback)
    if parts is not None:  # the whole loop compiled, runs on numba's threads
        res = _simulate_runs(plant, controller, trajectory, faults, np.arange(n_runs), dt,
                             n_steps, seed, position_std, torque_std, observers, feedback,
                             substeps, record, progress, parts, n_threads)
        return res._replace(references=references)
    if n_threads > 1 and n_runs >= 2 * _MIN_RUNS_PER_THREAD:
        groups = np.array_split(np.arange(n_runs), min(n_threads, n_runs // _MIN_RUNS_PER_THREAD))

        def part(i_group: tuple[int, np.ndarray]) -> SimResult:
            i, idx = i_group
            nb.set_num_threads(1)  # thread-local: this worker's kernels stay serial
            sub = FaultBatch(*(np.asarray(a)[idx] for a in faults))
            ref = trajectory.subset(idx) if per_run else trajectory
            return _simulate_runs(plant, controller, ref, sub, idx, dt, n_steps, seed,
                                  position_std, torque_std, observers, feedback, substeps,
                                  record, progress if i == 0 else None)

        with ThreadPoolExecutor(len(groups)) as pool:
            parts = list(pool.map(part, enumerate(groups)))
        cat = lambda xs: np.concatenate(xs, axis=0)  # noqa: E731
        first = parts[0]
        q_ref = (cat([r.q_ref for r in parts]) if per_run else
                 np.broadcast_to(first.q_ref[0], (n_runs,) + first.q_ref.shape[1:]))
        return SimResult(first.t, *(cat([getattr(r, f) for r in parts])
                                    for f in ("q", "qd", "y", "tau", "tau_meas")),
                         q_ref, cat([r.fault_class for r in parts]),
                         cat([r.fault_joint for r in parts]),
                         {name: ObserverOutput(*(cat([getattr(r.observers[name], f) for r in parts])
                                                 for f in ObserverOutput._fields))
                          for name in first.observers}, references)
    res = _simulate_runs(plant, controller, trajectory, faults, np.arange(n_runs), dt, n_steps,
                         seed, position_std, torque_std, observers, feedback, substeps, record,
                         progress)
    return res._replace(references=references)


def simulate_scenario(scenario, specs, seed: int, plant: RobotModel, controller: Controller,
                      n_steps: int | None = None,
                      progress: Callable[[int], None] | None = None,
                      references: SinusoidTrajectory | ReferenceBatch | None = None
                      ) -> SimResult:
    """Closed-loop runs of a scenario, one per fault specification.

    The scenario gives the reference, the time base and the measurement noise; run
    ``r`` carries ``specs[r]``. A thin layer over :func:`simulate`.

    The references are the scenario's unless given: with ``[trajectory] variation =
    "fixed"`` its one reference, with ``"per-run"`` run ``r``'s own draw from the
    family, seeded by ``seed`` (:meth:`~robofdc.trajectory.SinusoidTrajectory.for_runs`;
    the same seed, the same references, as for the noise).

    Parameters
    ----------
    scenario : Scenario
    specs : sequence of FaultSpec
        One per run.
    seed : int
        Seed of the measurement noise.
    plant : RobotModel
        The simulated robot (e.g. from :func:`robofdc.scenario.build_models`).
    controller : Controller
    n_steps : int, optional
        Recorded ticks (default ``scenario.simulation.n_steps``).
    progress : callable, optional
        As for :func:`simulate`.
    references : SinusoidTrajectory, FourierTrajectory or ReferenceBatch, optional
        Overrides the scenario's references (a batch: one per run).

    Returns
    -------
    SimResult
    """
    sim = scenario.simulation
    specs = list(specs)
    if references is None:
        references = scenario.trajectory.for_runs(seed, len(specs))
    return simulate(plant, controller, references,
                    FaultBatch.from_specs(specs, plant.n_joints),
                    dt=sim.dt, n_steps=sim.n_steps if n_steps is None else n_steps, seed=seed,
                    position_std=scenario.noise.position_std,
                    torque_std=scenario.noise.torque_std, progress=progress)


def _simulate_runs(plant, controller, trajectory, faults, run_index, dt, n_steps, seed,
                   position_std, torque_std, observers, feedback, substeps, record,
                   progress, compiled=None, threads=1) -> SimResult:
    """The time loop over one group of runs (``run_index``: their indices in the batch):
    in Python, or over ``compiled``'s kernels (from :func:`compiled_parts`) on ``threads``."""
    observers = dict(observers or {})
    n_runs = faults.n_runs
    n = plant.n_joints
    p = plant.params
    fr = plant.plant_friction
    t = np.arange(n_steps) * dt
    ref_all = trajectory.evaluate(t)  # (n_steps, n) shared, or (n_runs, n_steps, n)
    per_run = isinstance(trajectory, ReferenceBatch)
    pos_noise = NoiseStream(seed, run_index, n, position_std, stream=0)
    tq_noise = NoiseStream(seed, run_index, n, torque_std, stream=1)

    if per_run:
        q = ref_all.q[:, 0].copy()
        qd = ref_all.qd[:, 0].copy()
    else:
        q = np.tile(ref_all.q[0], (n_runs, 1))
        qd = np.tile(ref_all.qd[0], (n_runs, 1))
    q_next = np.empty_like(q)
    qd_next = np.empty_like(qd)
    y = np.empty_like(q)
    scratch = plant_scratch(n_runs, n)
    actuator = np.ascontiguousarray(faults.actuator, dtype=float)
    sensor = np.ascontiguousarray(faults.sensor, dtype=float)
    onset = np.ascontiguousarray(faults.onset, dtype=float)

    T = n_steps if record else 1
    rec = {k: np.empty((n_runs, T, n)) for k in ("q", "qd", "y", "tau", "tau_meas")}
    obs_rec = {name: [np.empty((n_runs, T, n)) for _ in ObserverOutput._fields]
               for name in observers}

    def ref_at(k: int) -> Reference:
        if per_run:
            return Reference(*(np.ascontiguousarray(x[:, k]) for x in ref_all))
        return Reference(ref_all.q[k], ref_all.qd[k], ref_all.qdd[k])

    y0_noise = pos_noise.next().copy()
    measure_batch(q, sensor, onset, 0.0, y0_noise, y)
    ctl_state = controller.init(y, ref_at(0), dt)
    obs_state = {name: o.init(y.copy(), dt) for name, o in observers.items()}
    if compiled is not None:
        run_chunks(*compiled, ctl_state, list(obs_state.values()),
                   list(observers).index(feedback) if feedback is not None else -1,
                   plant, q, qd, faults, t, ref_all, pos_noise, tq_noise, y0_noise, dt, substeps,
                   record, rec, list(obs_rec.values()), progress, threads)
    else:
        first = True
        for k in range(n_steps):
            tk = t[k]
            if not first:
                measure_batch(q, sensor, onset, tk, pos_noise.next(), y)
            first = False
            outs = {name: o.output(obs_state[name], y) for name, o in observers.items()}
            ctl_state, tau = controller.step(ctl_state, y, ref_at(k), outs.get(feedback), dt)
            tau_meas = tau + tq_noise.next()
            for name, o in observers.items():
                obs_state[name] = o.step(obs_state[name], y, tau_meas, dt)
            j = k if record else 0
            rec["q"][:, j] = q
            rec["qd"][:, j] = qd
            rec["y"][:, j] = y
            rec["tau"][:, j] = tau
            rec["tau_meas"][:, j] = tau_meas
            for name, out in outs.items():
                for arr, val in zip(obs_rec[name], out):
                    arr[:, j] = val
            plant_step_batch(p, fr, q, qd, np.ascontiguousarray(tau), actuator, onset, tk, dt,
                             substeps, q_next, qd_next, scratch)
            q, q_next = q_next, q
            qd, qd_next = qd_next, qd
            if progress is not None and (k + 1) % 256 == 0:
                progress(k + 1)
    fault_class, fault_joint = faults.labels(t if record else t[-1:])
    if per_run:
        q_ref = ref_all.q if record else ref_all.q[:, -1:]
    else:
        q_ref = np.broadcast_to(ref_all.q if record else ref_all.q[-1:], (n_runs, T, n))
    return SimResult(t if record else t[-1:], rec["q"], rec["qd"], rec["y"], rec["tau"],
                     rec["tau_meas"], q_ref, fault_class, fault_joint,
                     {name: ObserverOutput(*arrs) for name, arrs in obs_rec.items()})


def run_observer(observer: Observer, y: np.ndarray, tau: np.ndarray, dt: float) -> ObserverOutput:
    """Run an observer offline over recorded series.

    Parameters
    ----------
    observer : Observer
    y : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position, rad.
    tau : ndarray of shape (n_runs, n_steps, n_joints)
        Torque the observer reads, N*m.
    dt : float
        Sample period, s.

    Returns
    -------
    ObserverOutput
        Arrays of shape (n_runs, n_steps, n_joints); entry ``k`` is the output at tick
        ``k``, formed before the step with ``tau[:, k]``, as in the closed loop.
    """
    run = getattr(observer, "run", None)
    if run is not None:  # a compiled time loop, equal to the generic one (tested)
        return run(np.ascontiguousarray(y, dtype=float), np.ascontiguousarray(tau, dtype=float), dt)
    n_runs, n_steps, n = y.shape
    out = [np.empty((n_runs, n_steps, n)) for _ in ObserverOutput._fields]
    state = observer.init(np.ascontiguousarray(y[:, 0]), dt)
    for k in range(n_steps):
        yk = np.ascontiguousarray(y[:, k])
        o = observer.output(state, yk)
        for arr, val in zip(out, o):
            arr[:, k] = val
        state = observer.step(state, yk, np.ascontiguousarray(tau[:, k]), dt)
    return ObserverOutput(*out)
