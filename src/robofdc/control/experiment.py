"""The fault-tolerant control experiment's runs and metrics (paper Sec. 4.3, Figs. 8-11).

:func:`control_experiment` is the computation; :mod:`robofdc.experiments.control` (``robofdc
control``) writes its outputs and figures, and the control campaign
(:mod:`robofdc.campaign.control_tasks`) runs it once per design point.

Each controller runs the four conditions -- normal, actuator, sensor and
actuator-sensor fault (paper magnitudes by default, Eq. 59-61) -- as **one batch**
with the same reference, seed and noise, with the ANHVSO in the loop as the feedback
observer. (With ``[trajectory] variation = "per-run"`` condition ``i`` follows its own
reference, drawn from the seed; its normal counterpart below follows the same one.)
Metrics per controller, condition and joint (all on the **true** joint position, so
that a sensor fault is judged by where the arm is, not by what the sensor says):

``rms_tracking_error_rad``
    RMS of ``q - q_ref`` over the evaluation window ``[transient_s, end]``.
``max_position_difference_rad``, ``rms_position_difference_rad``
    max / RMS of ``|q_faulty - q_normal|`` (the quantity of Figs. 9-11) over
    ``[max(onset, transient_s), end]``, against a normal run with the *same* noise
    realisation, so the difference is caused by the fault alone; zero for the normal
    run.
``control_effort_Nm``
    RMS of the commanded torque over the evaluation window.
``max_abs_torque_Nm``, ``peak_abs_torque_Nm``, ``peak_torque_over_limit``
    Largest ``|tau|`` over the evaluation window and over the whole run (start-up
    included), and the latter over the robot's effort limit (0 where the model states
    none, as the PUMA 560).
``chattering_index``
    Fraction of the torque's variance (mean removed) above ``chatter_cutoff_hz``
    (default 50 Hz, well above the reference's 0.2-0.45 Hz and the loop bandwidth of
    about 3 Hz), from the periodogram over the evaluation window: 0 for a smooth
    torque, near 1 for one dominated by switching.

The first ``transient_s`` (default 0.5 s) are the closed loop's start-up transient
(integral states and filters settling), excluded from every metric.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from robofdc.control.ctc import baseline_controller
from robofdc.control.gains import ControlSettings
from robofdc.control.registry import (CONTROLLERS, NEEDS_OBSERVER, make_controller,
                                      parse_controllers)
from robofdc.errors import bad
from robofdc.faults import FaultBatch
from robofdc.identify.nominal import scenario_models
from robofdc.scenario import Scenario
from robofdc.sim import simulate
from robofdc.trajectory import ReferenceBatch

__all__ = ["FAULTS", "chattering_index", "control_experiment", "parse_faults",
           "reads_observer", "reference_record", "train_network_for"]

#: Faulty conditions, in the paper's order (Eq. 59-61).
FAULTS: tuple[str, ...] = ("actuator", "sensor", "actuator-sensor")


def parse_faults(value: str | Sequence[str], what: str = "--fault") -> tuple[str, ...]:
    """``"all"`` or one fault kind (or a sequence of them) -> the faulty conditions."""
    items = [value] if isinstance(value, str) else list(value)
    if items == ["all"]:
        return FAULTS
    if not items or any(v not in FAULTS for v in items) or len(set(items)) != len(items):
        raise bad(what, f"'all' or one of {list(FAULTS)}", value)
    return tuple(items)


def chattering_index(tau: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Share of the torque variance above ``cutoff_hz``.

    Parameters
    ----------
    tau : ndarray of shape (n_steps, n_joints)
        Torque, N*m.
    dt : float
        Sample period, s.
    cutoff_hz : float
        Cut-off, Hz.

    Returns
    -------
    ndarray of shape (n_joints,)
        In [0, 1]; 0 for a constant torque.
    """
    x = tau - tau.mean(axis=0)
    p = np.abs(np.fft.rfft(x, axis=0)) ** 2
    f = np.fft.rfftfreq(x.shape[0], dt)
    total = p[1:].sum(axis=0)
    high = p[f > cutoff_hz].sum(axis=0)
    return np.where(total > 0, high / np.where(total > 0, total, 1.0), 0.0)


def control_experiment(scenario: Scenario, settings: ControlSettings | None = None, *,
                       controllers: Sequence[str] = tuple(CONTROLLERS),
                       faults: Sequence[str] = FAULTS, duration: float | None = None,
                       seed: int | None = None,
                       progress: Callable[[str, int], None] | None = None,
                       network=None, observer_gains=None, transient_s: float = 0.5,
                       chatter_cutoff_hz: float = 50.0, keep_runs: bool = False) -> dict:
    """Run every controller under normal and faulty conditions and measure them.

    Parameters
    ----------
    scenario : Scenario
        Reference, noise, model mismatch, fault joint / magnitudes / onset
        (``scenario.fault``; its ``kind`` is replaced by each condition).
    settings : ControlSettings, optional
        Controller gains (the ``[control]`` section).
    controllers : sequence of str
        Subset of ``VSC, BVSC, FBVSC, MFBVSC, AMFBVSC``.
    faults : sequence of str
        Faulty conditions among :data:`FAULTS`; the normal run is always added.
    duration : float, optional
        Simulated time per run, s (default ``scenario.simulation.duration_s``).
    seed : int, optional
        Noise seed (default ``scenario.simulation.seed``); the same for every run.
    progress : callable, optional
        ``progress(controller, ticks_done)``.
    network : TorqueNetwork, optional
        Torque network of the ANHVSO for the controllers that do not get their own:
        with ``settings.train_network`` (default) every controller that reads the
        observer (VSC with ``vsc_compensate_fault``, MFBVSC / AMFBVSC with
        ``compensate_fault`` or ``use_observer_velocity``) gets a network trained on
        fault-free runs of itself (:func:`train_network_for`, seed ``seed +
        network_seed_offset``); a network trained on the computed-torque baseline is
        measured to be wrong under these controllers (docs/method-control.md). Without
        any, the ANHVSO runs on the nominal model alone.
    observer_gains : ObserverGains, optional
        ANHVSO gains.
    transient_s : float
        Start-up transient excluded from the metrics, s.
    chatter_cutoff_hz : float
        Cut-off of :func:`chattering_index`, Hz.
    keep_runs : bool
        Also return the simulated runs under ``"runs"``: controller -> ``(faulty,
        normal)``, two SimResults whose run ``i`` has the same noise.

    Returns
    -------
    dict
        ``{"metrics": controller -> condition -> metric -> list per joint (or scalar),
        "meta": {...}}`` (plus ``"runs"``).
    """
    from robofdc.observers import observer_bank

    settings = settings or ControlSettings()
    controllers = parse_controllers(list(controllers), "controllers")
    faults = parse_faults(list(faults), "faults")
    sim = scenario.simulation
    if duration is not None:
        sim = dataclasses.replace(sim, duration_s=duration)
    if seed is not None:
        sim = dataclasses.replace(sim, seed=seed)
    onset = scenario.fault.onset_s
    if not 0.0 <= transient_s < sim.duration_s:
        raise bad("transient_s", f"a number in [0, duration = {sim.duration_s:g})", transient_s)
    if not transient_s <= onset < sim.duration_s - 0.1:
        raise bad("fault.onset_s", f"a time in [transient {transient_s:g} s, duration - 0.1 s = "
                  f"{sim.duration_s - 0.1:g} s]", onset)
    plant, nominal = scenario_models(scenario, baseline_controller)
    traj = scenario.trajectory
    traj.check_limits(plant.q_min, plant.q_max, family=traj.variation == "per-run")
    conditions = ("normal",) + tuple(faults)
    specs = [dataclasses.replace(scenario.fault, kind="none" if c == "normal" else c)
             for c in conditions]
    batch = FaultBatch.from_specs(specs, plant.n_joints)
    # the simulator gives run r of a batch its own noise stream (spawn key r); the
    # normal reference of faulty run r is therefore run r of an all-normal batch, so that
    # faulty and normal runs differ by the fault alone (their noise is identical, and so
    # is their reference: both batches get the same references, run r's drawn for r)
    normal_batch = FaultBatch.from_specs([specs[0]] * len(specs), plant.n_joints)
    references = traj.for_runs(sim.seed, len(specs))
    plain = observer_bank(nominal, None, observer_gains)["ANHVSO"]
    given = observer_bank(nominal, network, observer_gains)["ANHVSO"]
    dt, n_steps = sim.dt, sim.n_steps
    metrics: dict = {}
    runs: dict = {}
    networks: dict = {}
    train_seed = sim.seed + settings.network_seed_offset
    for name in controllers:
        kw = dict(dt=dt, n_steps=n_steps, position_std=scenario.noise.position_std,
                  torque_std=scenario.noise.torque_std, feedback="ANHVSO")
        trains = settings.train_network and reads_observer(name, settings)
        parts = 3 if trains else 2
        observer = given
        if trains:
            cb = (lambda k, _n=name: progress(_n, k // 3)) if progress is not None else None
            net = train_network_for(name, plant, nominal, settings, scenario, dt, n_steps,
                                train_seed, plain, progress=cb)
            networks[name] = net
            observer = observer_bank(nominal, net, observer_gains)["ANHVSO"]
        kw["observers"] = {"ANHVSO": observer}
        # the compensated disturbance is Theta_hat + tau_nn: the controller gets the
        # network of its observer
        ctl = make_controller(name, nominal, settings, network=observer.network)
        done = (parts - 2) * n_steps
        cb = (lambda k, _n=name, _d=done: progress(_n, (_d + k) // parts)) if progress is not None else None
        res = simulate(plant, ctl, references, batch, progress=cb, seed=sim.seed, **kw)
        done += n_steps
        cb = (lambda k, _n=name, _d=done: progress(_n, (_d + k) // parts)) if progress is not None else None
        ref = simulate(plant, ctl, references, normal_batch, progress=cb, seed=sim.seed, **kw)
        metrics[name] = _metrics(res, ref, conditions, dt, transient_s, onset,
                             chatter_cutoff_hz, scenario.fault.joint, plant.tau_max)
        runs[name] = (res, ref)
    limit = [float(x) if np.isfinite(x) else None for x in plant.tau_max]
    meta = {"robot": plant.name, "conditions": list(conditions), "effort_limit_Nm": limit,
            "fault_joints": list(scenario.fault.joint),
            "onset_s": onset, "duration_s": sim.duration_s, "rate_hz": sim.rate_hz,
            "seed": sim.seed, "evaluation_window_s": [transient_s, sim.duration_s],
            "difference_window_s": [max(onset, transient_s), sim.duration_s],
            "chatter_cutoff_hz": chatter_cutoff_hz,
            "observer": "ANHVSO" + ("" if network is not None else " (no torque network)"),
            "observer_per_controller": {
                n: ("ANHVSO, network trained on fault-free runs of this controller "
                    f"(seed {train_seed}, {settings.network_train_runs} runs)" if n in networks
                    else "ANHVSO" + ("" if network is not None else " (no torque network)"))
                for n in controllers},
            "actuator_Nm": scenario.fault.actuator_Nm, "sensor_deg": scenario.fault.sensor_deg,
            "reference": reference_record(traj, references, conditions)}
    out = {"metrics": metrics, "meta": meta}
    if keep_runs:
        out["runs"] = runs
    return out


def reference_record(traj, references, conditions: Sequence[str]) -> dict:
    """``control_run.json``'s ``reference``: the variation and, per condition, the
    reference's parameters (factors on ``[trajectory]`` amplitude and frequency, phase
    in deg; every condition's normal counterpart follows the same)."""
    batch = references if isinstance(references, ReferenceBatch) else \
        ReferenceBatch.fixed(traj, len(conditions))
    return {"variation": traj.variation,
            "per_condition": {c: {"amplitude_scale": batch.amplitude_scale[i].tolist(),
                                  "frequency_scale": batch.frequency_scale[i].tolist(),
                                  "phase_deg": np.rad2deg(batch.phase[i]).tolist()}
                              for i, c in enumerate(conditions)}}


def reads_observer(name: str, settings: ControlSettings) -> bool:
    """Whether controller ``name`` uses the ANHVSO's fault estimate or velocity."""
    if name == "VSC":
        return settings.vsc_compensate_fault
    if name in NEEDS_OBSERVER:
        return settings.compensate_fault or settings.use_observer_velocity
    return False


def train_network_for(name: str, plant, nominal, settings: ControlSettings, scenario: Scenario,
                      dt: float, n_steps: int, seed: int, plain_observer, progress=None):
    """The ANHVSO torque network trained on fault-free runs of controller ``name``.

    The network must learn the friction and mass error *where the controller it serves
    drives the arm*: trained on the computed-torque baseline's runs, the ANHVSO's
    fault estimate on fault-free VSC / BVSC data has 1.5-2.6 N*m std on joint 1 (0.6
    with the matched network), and 26 N*m in the compensated MFBVSC loop, where the
    compensation drives the arm further from the training data (measured, see
    ``docs/method-control.md``). The training runs are ``settings.network_train_runs``
    fault-free runs of the same controller with fault compensation and observer velocity
    off (the ANHVSO without network in the loop), with the noise of ``seed`` (distinct
    from the test seed), trained with :func:`~robofdc.observers.train_torque_network`
    (``stride = 8``, ``max_iter = 200``: a few seconds). With ``[trajectory] variation
    = "per-run"`` the training runs draw their own references from ``seed``.
    """
    from robofdc.observers import train_torque_network
    st = dataclasses.replace(settings, compensate_fault=False, vsc_compensate_fault=False,
                             use_observer_velocity=False)
    ctl = make_controller(name, nominal, st)
    spec = dataclasses.replace(scenario.fault, kind="none")
    batch = FaultBatch.from_specs([spec] * settings.network_train_runs, plant.n_joints)
    refs = scenario.trajectory.for_runs(seed, settings.network_train_runs)
    res = simulate(plant, ctl, refs, batch, dt=dt, n_steps=n_steps, seed=seed,
                   position_std=scenario.noise.position_std, torque_std=scenario.noise.torque_std,
                   observers={"ANHVSO": plain_observer}, feedback="ANHVSO", progress=progress)
    return train_torque_network(nominal, res.y, res.tau_meas, dt, stride=8, max_iter=200)


def _metrics(res, ref, conditions, dt, transient_s, onset, cutoff, fault_joints,
             tau_max) -> dict:
    t = res.t
    win = t >= transient_s
    dwin = t >= max(onset, transient_s)
    err = res.q - res.q_ref
    out = {}
    for i, cond in enumerate(conditions):
        diff = np.abs(res.q[i, dwin] - ref.q[i, dwin])
        tau = res.tau[i, win]
        finite = bool(np.isfinite(res.q[i]).all() and np.isfinite(res.tau[i]).all())
        m = {
            "rms_tracking_error_rad": np.sqrt((err[i, win] ** 2).mean(axis=0)),
            "max_position_difference_rad": diff.max(axis=0),
            "rms_position_difference_rad": np.sqrt((diff ** 2).mean(axis=0)),
            "control_effort_Nm": np.sqrt((tau ** 2).mean(axis=0)),
            "max_abs_torque_Nm": np.abs(tau).max(axis=0),
            "peak_abs_torque_Nm": np.abs(res.tau[i]).max(axis=0),
            "chattering_index": chattering_index(tau, dt, cutoff),
            # the whole run, start-up included: |tau| / effort limit (0 where none)
            "peak_torque_over_limit": np.abs(res.tau[i]).max(axis=0) / tau_max,
        }
        m = {k: [float(x) for x in v] for k, v in m.items()}
        j = fault_joints[0] - 1
        m["fault_joint"] = int(fault_joints[0])
        m["at_fault_joint"] = {k: v[j] for k, v in m.items() if isinstance(v, list)}
        m["finite"] = finite
        out[cond] = m
    return out


