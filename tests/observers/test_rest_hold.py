"""The stick-aware momentum residual: held while a joint's velocity estimate says it
rests (ObserverGains.rest_hold_speed, MomentumSettings.rest_hold_speed)."""

import numpy as np
import pytest

from robofdc.config import load_scenario
from robofdc.control import baseline_controller
from robofdc.detection.momentum import MomentumSettings, momentum_residual
from robofdc.faults import FaultSpec
from robofdc.observers import ObserverGains, observer_bank
from robofdc.scenario import build_models
from robofdc.sim import run_observer, simulate_scenario


@pytest.fixture(scope="module")
def runs():
    """Fault-free runs of the default scenario on the stick-slip plant, the residuals'
    model equal to the plant (so that what remains is the friction at rest)."""
    sc, _ = load_scenario(None, {"simulation": {"duration_s": 3.0}})
    plant, _ = build_models(sc)
    ctrl = baseline_controller(sc, plant)
    res = simulate_scenario(sc, [FaultSpec(kind="none", onset_s=0.0)] * 8, 4, plant, ctrl,
                            references=sc.trajectory.draw(7, 8))
    return sc.simulation.dt, plant, res


def test_holding_every_tick_keeps_the_torque_residual_at_zero(runs):
    dt, plant, res = runs
    free = run_observer(observer_bank(plant)["HVSO"], res.y, res.tau_meas, dt)
    held = run_observer(observer_bank(plant, gains=ObserverGains(rest_hold_speed=1e3))["HVSO"],
                        res.y, res.tau_meas, dt)
    assert np.all(held.torque_residual == 0.0)
    assert np.abs(free.torque_residual[:, 100:]).max() > 0.05
    # the hold acts on the residual only: the state estimates are the same
    np.testing.assert_array_equal(held.position_residual, free.position_residual)
    np.testing.assert_array_equal(held.velocity, free.velocity)
    m = momentum_residual(plant, res.y, res.tau_meas, dt, MomentumSettings(rest_hold_speed=1e3))
    assert np.all(m.torque_residual == 0.0)


def test_hold_removes_the_residual_a_rest_leaves_behind(runs):
    """After a joint rests, the first-order residual carries the unknown holding friction
    for about 1/psi; held, it does not. Measured on joints 1-2 over the 0.2 s after each
    rest (true velocity exactly zero on the stick-slip plant)."""
    dt, plant, res = runs
    rest = res.qd[:, :, :2] == 0.0
    after = np.zeros_like(rest)
    for lag in range(1, 200):
        after[:, lag:] |= rest[:, :-lag]
    after &= ~rest
    after[:, :800] = False
    assert after.sum() > 500  # the runs do reverse and rest

    def rms(gains):
        r = run_observer(observer_bank(plant, gains=gains)["HVSO"], res.y, res.tau_meas, dt)
        return np.sqrt(np.mean(r.torque_residual[:, :, :2][after] ** 2))

    free, held = rms(ObserverGains(rest_hold_speed=0.0)), rms(ObserverGains(rest_hold_speed=0.02))
    assert held < 0.6 * free
