"""The compiled closed loop equals the Python loop bit for bit, and is taken only where
the controller and every observer offer their own compiled tick."""

import dataclasses

import numpy as np
import pytest

from robofdc.control import ComputedTorquePID
from robofdc.control.bvsc import BVSC
from robofdc.control.gains import ControlSettings
from robofdc.control.registry import CONTROLLERS, make_controller
from robofdc.faults import FaultBatch, FaultSpec
from robofdc.observers import TorqueNetwork, observer_bank
from robofdc.scenario import Scenario, build_models
from robofdc.sim import simulate
from robofdc.sim.compiled_loop import compiled_parts
from robofdc.sim.plant import NoiseStream

DT = 1e-3
FIELDS = ("t", "q", "qd", "y", "tau", "tau_meas", "q_ref", "fault_class", "fault_joint")


@pytest.fixture(scope="module")
def setup():
    s = Scenario()
    plant, nom = build_models(s)
    rng = np.random.default_rng(7)
    n, m = 6, 4
    # a network with an output of about 1 N*m: the controllers add it to Theta_hat
    net = TorqueNetwork(np.zeros(4 * n), np.ones(4 * n), rng.standard_normal((m, 4 * n)),
                        rng.standard_normal(m), rng.standard_normal((n, m)), np.zeros(n),
                        np.zeros(n), np.ones(n), np.ones(1), np.full(3 * n, -300.0),
                        np.full(3 * n, 300.0))
    specs = [FaultSpec(k, joint=(2,), onset_s=0.05)
             for k in ("none", "actuator", "sensor", "actuator-sensor")]
    return s, plant, nom, net, FaultBatch.from_specs(specs, 6)


class Protocol:
    """The protocol alone (no compiled tick): what a user's controller or observer is."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name

    def init(self, *args):
        return self.inner.init(*args)

    def step(self, *args):
        return self.inner.step(*args)

    def output(self, *args):
        return self.inner.output(*args)


def _run(s, plant, ctl, trajectory, faults, observers, feedback, **kw):
    return simulate(plant, ctl, trajectory, faults, dt=DT, seed=3,
                    position_std=s.noise.position_std, torque_std=s.noise.torque_std,
                    observers=observers, feedback=feedback, **kw)


def _assert_equal(a, b):
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert list(a.observers) == list(b.observers)
    for name in a.observers:
        for f, x, y in zip(a.observers[name]._fields, a.observers[name], b.observers[name]):
            assert np.array_equal(x, y), (name, f)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_compiled_loop_equals_python_loop(setup, name):
    s, plant, nom, net, faults = setup
    anhvso = observer_bank(nom, net)["ANHVSO"]
    # MFBVSC, AMFBVSC: with the observer's velocity and fault estimate (off by default)
    settings = ControlSettings(compensate_fault=True, use_observer_velocity=True)
    ctl = make_controller(name, nom, settings, network=net)
    obs = {"ANHVSO": anhvso}
    assert compiled_parts(ctl, obs, DT, "ANHVSO") is not None
    fast = _run(s, plant, ctl, s.trajectory, faults, obs, "ANHVSO", n_steps=200)
    slow = _run(s, plant, Protocol(ctl), s.trajectory, faults,
                {"ANHVSO": Protocol(anhvso)}, "ANHVSO", n_steps=200)
    _assert_equal(fast, slow)
    assert np.abs(fast.tau).max() > 1.0 and np.isfinite(fast.q).all()
    if name in ("VSC", "MFBVSC", "AMFBVSC"):  # Theta_hat + tau_nn reached the torque
        no_net = dataclasses.replace(ctl, network=None)
        other = _run(s, plant, no_net, s.trajectory, faults, obs, "ANHVSO", n_steps=200)
        assert not np.array_equal(other.tau, fast.tau)


def test_compiled_loop_per_run_references_observers_threads(setup):
    # the baseline with two observers and no feedback, per-run references, any threads,
    # the last tick only, and the progress calls of the Python loop
    s, plant, nom, net, faults = setup
    bank = observer_bank(nom, net)
    obs = {"VSO": bank["VSO"], "ANHVSO": bank["ANHVSO"]}
    refs = dataclasses.replace(s.trajectory, variation="per-run").for_runs(5, 4)
    ctl = ComputedTorquePID(nom)
    calls = {True: [], False: []}
    slow = _run(s, plant, Protocol(ctl), refs, faults, {k: Protocol(o) for k, o in obs.items()},
                None, n_steps=520, progress=calls[False].append)
    for threads in (1, 3):
        fast = _run(s, plant, ctl, refs, faults, obs, None, n_steps=520, threads=threads,
                    progress=calls[True].append)
        _assert_equal(fast, slow)
    assert calls[True] == 2 * calls[False] == 2 * [256, 512]
    last = _run(s, plant, ctl, refs, faults, obs, None, n_steps=520, record=False)
    assert np.array_equal(last.q[:, 0], slow.q[:, -1])
    assert np.array_equal(last.observers["VSO"].fault[:, 0], slow.observers["VSO"].fault[:, -1])


def test_python_loop_for_protocol_objects_and_overridden_steps(setup):
    s, plant, nom, net, faults = setup
    anhvso = observer_bank(nom)["ANHVSO"]
    obs = {"ANHVSO": anhvso}
    assert compiled_parts(Protocol(BVSC(nom)), obs, DT, "ANHVSO") is None
    assert compiled_parts(BVSC(nom), {"ANHVSO": Protocol(anhvso)}, DT, "ANHVSO") is None

    @dataclasses.dataclass(frozen=True)
    class Damped(BVSC):  # a user's variant in Python: its own step, its parent's kernel
        def step(self, state, y, ref, est, dt):
            state, tau = super().step(state, y, ref, est, dt)
            return state, 0.5 * tau

    ctl = Damped(nom)
    assert compiled_parts(ctl, obs, DT, "ANHVSO") is None
    halved = _run(s, plant, ctl, s.trajectory, faults, obs, "ANHVSO", n_steps=20)
    assert np.array_equal(halved.tau[:, 0], 0.5 * _run(s, plant, BVSC(nom), s.trajectory, faults,
                                                        obs, "ANHVSO", n_steps=1).tau[:, 0])
    # a controller reading an observer, in a loop without one: refused as before
    amf = make_controller("AMFBVSC", nom)
    assert compiled_parts(amf, {}, DT, None) is None
    with pytest.raises(ValueError, match="feedback"):
        _run(s, plant, amf, s.trajectory, faults, {}, None, n_steps=5)


def test_noise_take_equals_next():
    a = NoiseStream(4, np.array([2, 5]), 3, np.array([1.0, 2.0, 0.5]), chunk=7)
    b = NoiseStream(4, np.array([2, 5]), 3, np.array([1.0, 2.0, 0.5]), chunk=7)
    steps = [np.array([a.next().copy() for _ in range(m)]) for m in (1, 9, 3, 11)]
    taken = [b.take(m) for m in (1, 9, 3, 11)]
    for x, y in zip(steps, taken):
        assert np.array_equal(x, y)
    assert not NoiseStream(4, 2, 3, np.zeros(3)).take(5).any()
