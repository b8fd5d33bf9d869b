"""VSO / HVSO / NHVSO / ANHVSO: protocol equivalence, convergence, chattering, robustness."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from robofdc.experiments.simulate import run_scenario
from robofdc.faults import FaultBatch, FaultSpec
from robofdc.observers import ObserverGains, TorqueNetwork, observer_bank
from robofdc.robots import puma560
from robofdc.scenario import NoiseSpec, Scenario, SimulationSettings, build_models
from robofdc.sim import run_observer, simulate
from robofdc.control import baseline_controller

DT = 1e-3


def random_network(seed: int = 3, hidden: int = 8) -> TorqueNetwork:
    """A seeded random network (small weights, output of a few N*m)."""
    rng = np.random.default_rng(seed)
    n = 6
    return TorqueNetwork(rng.normal(size=24) * 0.1, np.ones(24), rng.normal(size=(hidden, 24)) * 0.5,
                         rng.normal(size=hidden) * 0.1, rng.normal(size=(n, hidden)) * 0.5,
                         np.zeros(n), np.zeros(n), np.ones(n), np.array([0.01]),
                         -np.full(18, 5.0), np.full(18, 5.0))


@functools.lru_cache(maxsize=None)
def sim(kind: str = "none", noise: float = 1.0, matched: bool = False, duration: float = 2.0,
        runs: int = 2):
    """Closed-loop runs and the observers' nominal model.

    ``matched``: the plant is the PUMA 560 *without friction* and the nominal model is
    the plant itself, so that "no mismatch" holds exactly (Coulomb friction makes the
    disturbance discontinuous at velocity reversals, which no observer follows
    instantly; that case is the default mismatch).
    """
    sc = Scenario(simulation=SimulationSettings(duration_s=duration, runs=runs, seed=11),
                  noise=NoiseSpec(position_deg=0.001 * noise, torque_Nm=0.01 * noise),
                  fault=FaultSpec(kind=kind, joint=(2,), onset_s=0.5))
    if not matched:
        return run_scenario(sc), build_models(sc)[1]
    plant = puma560(motor_inertia=True, friction=False)
    faults = FaultBatch.from_specs([sc.fault] * runs)
    res = simulate(plant, baseline_controller(sc, plant), sc.trajectory, faults, dt=DT,
                   n_steps=sc.simulation.n_steps, seed=11, position_std=sc.noise.position_std,
                   torque_std=sc.noise.torque_std)
    return res, plant


class _NoRun:
    """Hides an observer's compiled ``run`` so that run_observer uses the protocol."""

    def __init__(self, obs):
        self._o = obs
        self.name = obs.name

    def init(self, y0, dt):
        return self._o.init(y0, dt)

    def output(self, state, y):
        return self._o.output(state, y)

    def step(self, state, y, tau, dt):
        return self._o.step(state, y, tau, dt)


def hf_energy(x: np.ndarray, dt: float = DT, cutoff_hz: float = 50.0) -> np.ndarray:
    """Mean power above ``cutoff_hz`` of ``x`` (n_runs, n_steps, n) per joint (Parseval)."""
    X = np.fft.rfft(x - x.mean(axis=1, keepdims=True), axis=1)
    f = np.fft.rfftfreq(x.shape[1], dt)
    return (np.abs(X[:, f > cutoff_hz]) ** 2).sum(axis=1).mean(axis=0) * 2 / x.shape[1] ** 2


def test_compiled_run_equals_protocol_and_batch_equals_per_run():
    res, nominal = sim("actuator", duration=0.4)
    y, tau = res.y, res.tau_meas
    for name, obs in observer_bank(nominal, random_network()).items():
        fast = run_observer(obs, y, tau, DT)
        slow = run_observer(_NoRun(obs), y, tau, DT)
        one = obs.run(y[1:2], tau[1:2], DT)
        for f, a, b, c in zip(fast._fields, fast, slow, one):
            assert a.shape == y.shape
            # the same per-robot compiled function runs in both paths: bit-identical
            np.testing.assert_array_equal(a, b, err_msg=f"{name}.{f}")
            np.testing.assert_array_equal(a[1:2], c, err_msg=f"{name}.{f} batch")


def test_step_is_pure():
    res, nominal = sim("none", duration=0.4)
    obs = observer_bank(nominal)["HVSO"]
    s0 = obs.init(res.y[:, 0], DT)
    copy = [a.copy() for a in s0]
    obs.step(s0, res.y[:, 0], res.tau_meas[:, 0], DT)
    for a, b in zip(s0, copy):
        np.testing.assert_array_equal(a, b)


def test_residuals_vanish_without_noise_mismatch_or_fault():
    res, nominal = sim("none", noise=0.0, matched=True)
    for name, obs in observer_bank(nominal).items():
        out = obs.run(res.y, res.tau_meas, DT)
        late = slice(1000, None)
        # the observers' Taylor drift against the plant's RK4 step leaves a one-step
        # prediction error O(dt^3 * jerk); 1e-6 rad is 1/17 of the encoder noise std
        assert np.abs(out.position_residual[:, late]).max() < 1e-6, name
        # momentum residual: 2.5 % of the 0.2 N*m fault; what is left is the Euler
        # integration of the momentum identity at 1 kHz (measured 1e-3 - 2.5e-3 N*m)
        rms = np.sqrt(np.mean(out.torque_residual[:, late] ** 2))
        assert rms < 5e-3, (name, rms)


@pytest.mark.parametrize("name", ["VSO", "HVSO", "ANHVSO"])
def test_fault_estimate_converges_to_actuator_fault(name):
    res, nominal = sim("actuator", noise=0.0, matched=True)
    out = observer_bank(nominal)[name].run(res.y, res.tau_meas, DT)
    late = slice(1000, None)  # 0.5 s after the onset: >> 1/psi and the HOSM transient
    # tolerance 0.025 N*m = 12 % of the fault: the VSO's equivalent injection carries
    # the steady velocity bias mu1*s (~0.18 measured), the HVSO family the boundary
    # layer and O(dt) drift error; joints 1 and 3 are the reference for "no fault"
    est = out.fault[:, late, 1].mean()
    assert abs(est - 0.2) < 0.025, (name, est)
    assert abs(out.torque_residual[:, late, 1].mean() - 0.2) < 0.01, name
    other = out.fault[:, late][:, :, [0, 3, 4, 5]].mean(axis=(0, 1))
    assert np.all(np.abs(other) < 0.05), (name, other)


def test_hvso_chatters_less_than_vso():
    # with the paper's 0.001 deg / 0.01 N*m noise: high-frequency (> 50 Hz) energy of
    # the fault estimate and of the velocity estimate (paper Figs. 3-4)
    # and of the velocity-estimation error
    res, nominal = sim("none")
    bank = observer_bank(nominal)
    late = slice(500, None)
    v, h = (bank[k].run(res.y, res.tau_meas, DT) for k in ("VSO", "HVSO"))
    ratio_fault = hf_energy(v.fault[:, late]) / hf_energy(h.fault[:, late])
    # velocity: the estimation *error* (the true velocity itself carries the HF of the
    # noisy computed-torque command, the same for every observer)
    ratio_vel = (hf_energy((v.velocity - res.qd)[:, late])
                 / hf_energy((h.velocity - res.qd)[:, late]))
    # default mismatch (no friction in the nominal model), seed 11, 2 runs x 1.5 s:
    # measured fault ratio 3.3, 8.5, 30, 1.6e3, 2.5e4, 1.6e4 (joints 1..6; the HVSO's
    # residual HF energy on joints 1-2 comes from following the unmodelled Coulomb
    # friction); 2x leaves room for seeds
    assert np.all(ratio_fault > 2.0), ratio_fault
    # measured velocity-error ratio 197, 46, 15, 124, 166, 111
    assert np.all(ratio_vel > 5.0), ratio_vel


def test_no_numerical_chattering_without_noise():
    # noise-free, matched model, constant fault: the continuous HOSM observer slides
    # without chattering; the discrete one must not invent it
    res, nominal = sim("actuator", noise=0.0, matched=True)
    out = observer_bank(nominal)["HVSO"].run(res.y, res.tau_meas, DT)
    hf = hf_energy(out.fault[:, 1000:])
    # 1e-3 (N*m)^2: an oscillation of 0.045 N*m rms; the pure implicit sign measured 0.58
    assert np.all(hf < 1e-3), hf


def test_no_nan_over_random_scenarios():
    rng = np.random.default_rng(2024)
    sc = Scenario()
    plant, nominal = build_models(sc)
    bank = observer_bank(nominal, random_network())
    for noise in (0.0, 10.0):
        specs = []
        for _ in range(4):
            kind = ["none", "actuator", "sensor", "actuator-sensor"][rng.integers(4)]
            specs.append(FaultSpec(kind=kind, joint=(int(rng.integers(1, 7)),),
                                   actuator_Nm=float(rng.uniform(-2.0, 2.0)),
                                   sensor_deg=float(rng.uniform(-0.15, 0.15)),
                                   onset_s=float(rng.uniform(0.1, 0.6))))
        res = simulate(plant, baseline_controller(sc, nominal), sc.trajectory,
                       FaultBatch.from_specs(specs), dt=DT, n_steps=800, seed=5,
                       position_std=sc.noise.position_std * noise,
                       torque_std=sc.noise.torque_std * noise)
        for name, obs in bank.items():
            out = obs.run(res.y, res.tau_meas, DT)
            for f, a in zip(out._fields, out):
                assert np.all(np.isfinite(a)), (name, f, noise)


def test_closed_loop_protocol_matches_offline_run():
    # observers inside simulate() (protocol path) equal run() on the recorded series
    sc = Scenario()
    plant, nominal = build_models(sc)
    bank = observer_bank(nominal, random_network())
    res = simulate(plant, baseline_controller(sc, nominal), sc.trajectory,
                   FaultBatch.from_specs([FaultSpec(kind="actuator", onset_s=0.1)] * 2),
                   dt=DT, n_steps=300, seed=1, position_std=sc.noise.position_std,
                   torque_std=sc.noise.torque_std, observers=bank)
    for name, obs in bank.items():
        off = obs.run(res.y, res.tau_meas, DT)
        for a, b in zip(res.observers[name], off):
            np.testing.assert_array_equal(a, b)


def test_init_rejects_bad_input():
    from robofdc.errors import ConfigError
    res, nominal = sim("none", duration=0.4)
    obs = observer_bank(nominal)["VSO"]
    with pytest.raises(ConfigError):
        obs.init(np.zeros((2, 5)), DT)
    with pytest.raises(ConfigError):
        obs.init(np.zeros((2, 6)), 0.5)  # psi * dt >= 1
