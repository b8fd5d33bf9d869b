"""No instability: every controller over 100 random noise streams, fault kinds, joints,
signs and onsets (short runs, one batch per controller)."""

import numpy as np
import pytest

from robofdc.control.registry import CONTROLLERS, make_controller
from robofdc.scenario import build_models
from robofdc.faults import FAULT_KINDS, FaultBatch, FaultSpec
from robofdc.observers import observer_bank
from robofdc.scenario import Scenario
from robofdc.sim import simulate

N_RUNS = 100
DURATION_S = 0.4


@pytest.fixture(scope="module")
def batch():
    rng = np.random.default_rng(20260101)
    specs = []
    for _ in range(N_RUNS):
        specs.append(FaultSpec(kind=str(rng.choice(FAULT_KINDS)), joint=(int(rng.integers(1, 7)),),
                               actuator_Nm=float(rng.choice([-1, 1]) * rng.uniform(0.1, 2.0)),
                               sensor_deg=float(rng.choice([-1, 1]) * rng.uniform(0.005, 0.05)),
                               onset_s=float(rng.uniform(0.05, 0.3))))
    return FaultBatch.from_specs(specs), int(rng.integers(0, 2**31))


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_no_nan_no_blow_up(batch, name):
    faults, seed = batch
    s = Scenario()
    plant, nom = build_models(s)
    res = simulate(plant, make_controller(name, nom), s.trajectory, faults, dt=1e-3,
                   n_steps=int(DURATION_S * 1000), seed=seed,
                   position_std=s.noise.position_std, torque_std=s.noise.torque_std,
                   observers={"ANHVSO": observer_bank(nom)["ANHVSO"]}, feedback="ANHVSO")
    assert np.isfinite(res.q).all() and np.isfinite(res.tau).all()
    # PUMA 560 peak joint torques are O(100) N*m; a blow-up is orders above
    assert np.abs(res.tau).max() < 500.0
    # and the arm stays on the reference (start-up transient included), rad
    assert np.abs(res.q - res.q_ref).max() < 0.1


@pytest.mark.parametrize("name", ["CTC"] + list(CONTROLLERS))
def test_each_run_follows_its_own_reference(name):
    """References of shape (n_runs, n): run 0 on the base reference is bit for bit the
    shared-reference run, and every run tracks its own reference, not run 0's."""
    from robofdc.control import baseline_controller
    from robofdc.trajectory import ReferenceBatch
    s = Scenario()
    plant, nom = build_models(s)
    ctl = baseline_controller(s, nom) if name == "CTC" else make_controller(name, nom)
    refs = ReferenceBatch.concatenate([ReferenceBatch.fixed(s.trajectory, 1),
                                       s.trajectory.draw(1, 3)])
    faults = FaultBatch.from_specs([FaultSpec("none")] * 4)
    kw = dict(dt=1e-3, n_steps=300, seed=2, position_std=s.noise.position_std,
              torque_std=s.noise.torque_std, observers={"ANHVSO": observer_bank(nom)["ANHVSO"]},
              feedback="ANHVSO")
    per_run = simulate(plant, ctl, refs, faults, **kw)
    shared = simulate(plant, ctl, s.trajectory, faults, **kw)
    np.testing.assert_array_equal(per_run.q[0], shared.q[0])
    np.testing.assert_array_equal(per_run.tau[0], shared.tau[0])
    err_own = np.abs(per_run.q - per_run.q_ref).max(axis=(1, 2))
    err_run0 = np.abs(per_run.q[1:] - per_run.q_ref[:1]).max(axis=(1, 2))
    assert err_own.max() < 0.05 and err_run0.min() > 0.05, (err_own, err_run0)
