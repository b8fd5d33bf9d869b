"""Data-set design of the diagnosis: which runs to simulate, which windows to keep.

* every run follows its own reference, drawn from the ``[trajectory]`` family
  (``[diagnosis] motion = "varied"``, the default; run ``i``'s from its own child seed,
  :meth:`~robofdc.trajectory.SinusoidTrajectory.draw`) or the scenario's one reference
  (``"fixed"``), at ``[simulation] rate_hz``, with its own measurement noise, for
  ``[simulation] duration_s`` (onset labels: until the last possible onset window
  ends, ``onset_max_s + window_s``);
* a fault run has one fault on one joint drawn uniformly from ``fault_joints``, with a
  random sign, the scenario's magnitudes (``[fault] actuator_Nm``, ``sensor_deg``; times
  a factor drawn log-uniformly in ``[1, fault_size_max]`` when that is above 1) and
  an onset drawn uniformly in ``[onset_min_s, onset_max_s]``; the same number of runs
  per fault class, and normal runs (every fourth round with onset labels);
* a window ``[s, s + W)`` is a *candidate* sample if it starts after ``warmup_s``
  (observer and controller start-up transients) and either lies wholly before the
  onset or is a normal run's (label ``normal``), or is a fault window (label = the
  run's fault class): with ``labels = "onset"`` (default) a window that holds the onset
  and at least ``min_fault_s`` of faulty time, with ``"post-onset"`` a window that
  starts at or after the onset; every other window is left out
  (:func:`candidate_windows`);
* with ``fault_windows_per_run = N > 0`` only ``N`` fault windows of each fault run,
  drawn at random, stay candidates (:func:`cap_fault_windows`), so that a class's
  samples come from more runs;
* each class keeps exactly ``samples / 4`` candidates, drawn at random without
  replacement (the simulated candidates outnumber them by a design margin); with
  ``normal_windows = "time-matched"`` the normal ones with the fault windows'
  start-time distribution (:func:`time_matched_weights`).

``docs/diagnosis.md`` ("Data-set design, and why") gives the reasons.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robofdc.diagnosis.settings import DiagnosisSettings, check_samples, check_time_base
from robofdc.faults import CLASSES, FaultSpec
from robofdc.scenario import Scenario
from robofdc.seeds import sub_seed
from robofdc.trajectory import ReferenceBatch

#: Onset labels: one normal run per this many runs of each fault class.
NORMAL_RUN_EVERY = 4
#: ``sub_seed(seed, REFERENCE_SEED_KEY)`` seeds the data-set runs' references.
REFERENCE_SEED_KEY = 6


class RunDesign(NamedTuple):
    """The runs of a data set and the windows kept from them.

    Attributes
    ----------
    specs : list of FaultSpec
        One per run (``kind="none"`` for normal runs).
    run_class : ndarray of shape (n_runs,), int8
        Fault class of each run (0 for normal runs).
    run, start : ndarray of shape (n_samples,), int64
        Run index and first tick of each kept window, sorted by run then time.
    label : ndarray of shape (n_samples,), int8
        Class index of each kept window.
    window, hop : int
        Window length and hop, ticks.
    n_steps : int
        Ticks of the longest run.
    dt : float
        Tick period, s.
    run_steps : ndarray of shape (n_runs,), int64
        Ticks each run needs (no kept window ends later); runs are ordered by it.
    references : ReferenceBatch
        The reference of each run: with ``motion = "varied"`` run ``i``'s draw from the
        scenario's family, ``SinusoidTrajectory.draw(sub_seed(seed,
        REFERENCE_SEED_KEY), n_runs)`` (it depends on the seed and ``i`` only); with
        ``"fixed"`` the scenario's reference for every run.
    """

    specs: list
    run_class: np.ndarray
    run: np.ndarray
    start: np.ndarray
    label: np.ndarray
    window: int
    hop: int
    n_steps: int
    dt: float
    run_steps: np.ndarray
    references: ReferenceBatch | None = None


def _seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(seed).spawn(n)


def candidate_windows(fault_class: np.ndarray, onset_tick: np.ndarray, n_steps: int,
                      window: int, hop: int, warm: int, fault_ticks: int | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate windows of runs and their labels, vectorised over runs.

    ``fault_ticks=None``: post-onset labels (a fault window starts at or after the
    onset). Otherwise onset labels: a fault window holds the onset tick and at least
    ``fault_ticks`` faulty ticks (``start <= onset <= start + window - fault_ticks``).
    Windows wholly before the onset are normal; every other window is left out.

    Parameters
    ----------
    fault_class : ndarray of shape (n_runs,)
        Class index of each run (0 for normal runs).
    onset_tick : ndarray of shape (n_runs,)
        First faulty tick of each run (ignored for normal runs).
    n_steps : int
        Ticks of every run; no window ends later.
    window, hop, warm : int
        Window length, distance between window starts and first start, ticks.
    fault_ticks : int, optional
        Least faulty ticks of an onset-labelled fault window (None: post-onset labels).

    Returns
    -------
    run, start, label : ndarray of shape (n_candidates,)
        Run index (int64), first tick (int64) and class index (int8) of each candidate,
        sorted by run then start.
    """
    starts = np.arange(warm, n_steps - window + 1, hop, dtype=np.int64)
    n_runs = fault_class.shape[0]
    run = np.repeat(np.arange(n_runs, dtype=np.int64), starts.size)
    s = np.tile(starts, n_runs)
    on = onset_tick[run]
    cls = fault_class[run].astype(np.int8)
    if fault_ticks is None:
        after = (cls > 0) & (s >= on)
    else:
        after = (cls > 0) & (s <= on) & (on <= s + window - fault_ticks)
    before = (cls == 0) | (s + window <= on)
    keep = after | before
    label = np.where(after, cls, 0).astype(np.int8)
    return run[keep], s[keep], label[keep]


def cap_fault_windows(run: np.ndarray, start: np.ndarray, label: np.ndarray, cap: int,
                      rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keep at most ``cap`` fault windows (label > 0) of each run, drawn at random;
    normal windows are kept. Arrays of shape (n_candidates,), sorted by run then start
    (the order is kept)."""
    fault = np.flatnonzero(label > 0)
    order = fault[np.lexsort((rng.random(fault.size), run[fault]))]
    first = np.searchsorted(run[order], run[order], side="left")
    keep = np.ones(label.shape, dtype=bool)
    keep[order[np.arange(order.size) - first >= cap]] = False
    return run[keep], start[keep], label[keep]


def time_matched_weights(start: np.ndarray, label: np.ndarray, bin_ticks: int) -> np.ndarray:
    """Draw probabilities of the normal candidates that give the drawn normal windows the
    start-time distribution of the fault windows.

    The starts are binned (``bin_ticks`` wide); a normal candidate in bin ``b`` gets a
    weight proportional to ``fault share of b / normal share of b`` (bins without fault
    windows a millionth of the mean weight, so that a draw never runs out).

    Parameters
    ----------
    start, label : ndarray of shape (n_candidates,)
        First tick and class of every candidate.
    bin_ticks : int

    Returns
    -------
    ndarray of shape (n_normal_candidates,)
        Probabilities (sum 1) in the order of ``np.flatnonzero(label == 0)``.
    """
    b = (start - start.min()) // max(1, int(bin_ticks))
    nb = int(b.max()) + 1
    fault = np.bincount(b[label > 0], minlength=nb) / max(1, int(np.sum(label > 0)))
    normal = np.bincount(b[label == 0], minlength=nb) / max(1, int(np.sum(label == 0)))
    w = np.where(normal > 0, fault / np.maximum(normal, 1e-300), 0.0)[b[label == 0]]
    w = np.maximum(w, 1e-6 * max(w.mean(), 1e-300))
    return w / w.sum()


def design_runs(scenario: Scenario, settings: DiagnosisSettings, samples: int, seed: int,
                margin: float = 0.1) -> RunDesign:
    """Choose the runs and the windows of a data set of ``samples`` samples.

    Parameters
    ----------
    scenario : Scenario
        Time base (``[simulation]``) and fault magnitudes (``[fault]``).
    settings : DiagnosisSettings
    samples : int
        Total samples; a multiple of 4 (one quarter per class).
    seed : int
    margin : float
        Candidate surplus per fault class the number of runs is sized for.

    Returns
    -------
    RunDesign
    """
    samples = check_samples(samples)
    n_per_class = samples // len(CLASSES)
    sim = scenario.simulation
    dt = sim.dt
    n_steps = settings.max_run_steps(sim.n_steps, sim.rate_hz)
    window, hop, warm = settings.ticks(sim.rate_hz)
    check_time_base(scenario, settings)
    onset_labels = settings.labels == "onset"
    fault_ticks = settings.fault_ticks(sim.rate_hz) if onset_labels else None
    s_design, = _seeds(seed, 1)
    rng = np.random.default_rng(s_design)

    t_on = 0.5 * (settings.onset_min_s + settings.onset_max_s)
    if onset_labels:  # fault windows per fault run
        post_mean = max(1.0, (window - fault_ticks) / hop + 1)
    else:
        post_mean = max(1.0, (n_steps - window - t_on / dt) / hop + 1)
    cap = settings.fault_windows_per_run
    if cap:
        post_mean = min(post_mean, cap)
    runs_per_class = max(settings.min_runs_per_class,
                         int(math.ceil((1.0 + margin) * n_per_class / post_mean)))

    act_mag = abs(scenario.fault.actuator_Nm)
    sen_mag = abs(scenario.fault.sensor_deg)
    specs: list[FaultSpec] = []
    run_class: list[int] = []

    def draw(kind: str) -> FaultSpec:
        joint = int(rng.choice(settings.fault_joints))
        sa, ss = (rng.choice([-1.0, 1.0], size=2) if settings.random_sign else (1.0, 1.0))
        onset = float(rng.uniform(settings.onset_min_s, settings.onset_max_s))
        # drawn only when asked for, so that the paper's single size keeps its design
        size = (math.exp(rng.uniform(0.0, math.log(settings.fault_size_max)))
                if settings.fault_size_max > 1.0 else 1.0)
        return FaultSpec(kind=kind, joint=(joint,), actuator_Nm=sa * size * act_mag,
                         sensor_deg=ss * size * sen_mag, onset_s=onset)

    # Interleave classes so that every chunk of runs holds all four. Onset labels take
    # few fault windows per run but leave hundreds of normal windows before each onset,
    # so a normal run is simulated only every NORMAL_RUN_EVERY rounds (at least
    # min_runs_per_class of them).
    normal_every = NORMAL_RUN_EVERY if onset_labels else 1
    rounds = 0
    while True:
        while rounds < runs_per_class:
            for c, kind in enumerate(("none",) + CLASSES[1:]):
                if c == 0 and rounds % normal_every and rounds >= settings.min_runs_per_class:
                    continue
                specs.append(FaultSpec(kind="none", onset_s=0.0) if c == 0 else draw(kind))
                run_class.append(c)
            rounds += 1
        rc = np.asarray(run_class, dtype=np.int8)
        onset_tick = np.asarray([int(math.ceil(s.onset_s / dt - 1e-9)) for s in specs])
        run, start, label = candidate_windows(rc, onset_tick, n_steps, window, hop, warm,
                                              fault_ticks)
        counts = np.bincount(label, minlength=len(CLASSES))
        if cap:  # at most cap fault windows of each fault run will be candidates
            per_run = np.minimum(np.bincount(run[label > 0], minlength=rc.size), cap)
            counts[1:] = np.bincount(rc, weights=per_run, minlength=len(CLASSES))[1:]
        if counts.min() >= n_per_class:
            break
        runs_per_class += max(1, int(math.ceil(runs_per_class * 0.1)))

    if onset_labels:
        # Nothing after a fault run's last onset window is used: order the runs by the
        # ticks they need so that each simulated chunk stops near its runs' own ends
        # (a fifth fewer ticks at the defaults than simulating every run to the end).
        # Every kept window of a fault run ends by onset + window, inside its run.
        run_steps = np.where(rc > 0, np.minimum(onset_tick + window + 1, n_steps), n_steps)
        order = np.argsort(run_steps, kind="stable")
        specs = [specs[i] for i in order]
        rc, onset_tick, run_steps = rc[order], onset_tick[order], run_steps[order]
        run, start, label = candidate_windows(rc, onset_tick, n_steps, window, hop, warm,
                                              fault_ticks)
    else:
        run_steps = np.full(rc.shape, n_steps, dtype=np.int64)

    _, s_pick, s_cap = _seeds(seed, 3)
    if cap:
        run, start, label = cap_fault_windows(run, start, label, cap,
                                              np.random.default_rng(s_cap))
    # Exactly n_per_class windows per class, drawn without replacement.
    pick_rng = np.random.default_rng(s_pick)
    weights = (time_matched_weights(start, label, window // 10) if settings.normal_windows
               == "time-matched" else None)
    keep = np.concatenate([pick_rng.choice(
        np.flatnonzero(label == c), n_per_class, replace=False,
        p=weights if c == 0 else None) for c in range(len(CLASSES))])
    keep.sort()  # candidates are in (run, start) order already
    # drawn for the final run order, so that run i's reference is a function of (seed, i)
    if settings.motion == "varied":
        references = scenario.trajectory.draw(sub_seed(seed, REFERENCE_SEED_KEY), len(specs))
    else:
        references = ReferenceBatch.fixed(scenario.trajectory, len(specs))
    return RunDesign(specs, rc, run[keep], start[keep], label[keep], window, hop, n_steps, dt,
                     run_steps.astype(np.int64), references)


def observable_windows(qd: np.ndarray, specs, run: np.ndarray, start: np.ndarray,
                       window: int, label: np.ndarray, fault_ticks: int, dt: float
                       ) -> np.ndarray:
    """Whether each window's fault could be seen at all, from the plant's true velocity.

    * An actuator (or actuator-sensor) window is observable when its faulty joint
      slides (true velocity not exactly zero: the stick-slip plant holds a resting
      joint at zero to round-off) on at least ``fault_ticks`` of the window's faulty
      ticks: while the joint rests, a fault below the breakaway torque moves nothing.
    * A sensor window is observable when it holds the onset (the step in the
      measurement; the observers follow the offset afterwards).
    * Normal windows are always observable (always scored).

    Parameters
    ----------
    qd : ndarray of shape (n_runs, n_steps, n_joints)
        True joint velocity of the runs, rad/s.
    specs : sequence of FaultSpec
        The runs' faults (index = ``run``).
    run, start, label : ndarray of shape (n_samples,)
        Run (index into ``qd``), first tick and class of each window.
    window, fault_ticks : int
        Window length and least faulty sliding ticks (``min_fault_s``), ticks.
    dt : float
        Tick period, s.

    Returns
    -------
    ndarray of shape (n_samples,), bool
    """
    out = np.ones(run.shape, dtype=bool)
    onset = np.asarray([int(np.ceil(s.onset_s / dt - 1e-9)) for s in specs], dtype=np.int64)
    joint = np.asarray([s.joint[0] - 1 if s.kind != "none" else 0 for s in specs])
    end = start + window
    on = onset[run]
    sensor = label == CLASSES.index("sensor")
    out[sensor] = (start[sensor] <= on[sensor]) & (on[sensor] < end[sensor])
    act = np.flatnonzero((label == CLASSES.index("actuator"))
                         | (label == CLASSES.index("actuator-sensor")))
    if act.size:
        sliding = (qd[:, :, :] != 0.0)
        # sliding ticks of the faulty joint from the onset (or the window start) to the end
        cum = np.zeros((qd.shape[0], qd.shape[1] + 1, qd.shape[2]))
        np.cumsum(sliding, axis=1, out=cum[:, 1:])
        r, j = run[act], joint[run[act]]
        lo = np.maximum(start[act], on[act])
        n_slide = cum[r, end[act], j] - cum[r, lo, j]
        out[act] = n_slide >= fault_ticks
    return out

