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
    assert np.abs(res.q - res.q_ref[None]).max() < 0.1
