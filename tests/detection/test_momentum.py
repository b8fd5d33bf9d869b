"""The classical generalized-momentum residual (:mod:`robofdc.detection.momentum`)."""

from dataclasses import replace

import numpy as np
import pytest

from robofdc.detection.momentum import MomentumSettings, momentum_residual, window_statistics
from robofdc.errors import ConfigError
from robofdc.faults import FaultSpec
from robofdc.scenario import NoiseSpec, Scenario

DT = 1e-3


@pytest.fixture(scope="module")
def exact_runs():
    """Closed-loop runs on a plant the model matches exactly, without noise or friction
    (Coulomb friction evaluated at a lagging velocity estimate jumps by twice its size at
    every reversal): fault-free, a +0.2 N*m actuator step on joint 3 and a sensor offset
    on joint 5."""
    from robofdc.control import baseline_controller
    from robofdc.robots import puma560
    from robofdc.sim import simulate_scenario
    sc = Scenario(noise=NoiseSpec(position_deg=(0.0,) * 6, torque_Nm=(0.0,) * 6))
    sc = replace(sc, simulation=replace(sc.simulation, duration_s=1.6))
    plant = nominal = puma560(motor_inertia=True, friction=False)
    specs = [FaultSpec(kind="none", onset_s=0.0),
             FaultSpec(kind="actuator", joint=(3,), actuator_Nm=0.2, onset_s=1.0),
             FaultSpec(kind="sensor", joint=(5,), sensor_deg=0.015, onset_s=1.0)]
    res = simulate_scenario(sc, specs, 0, plant, baseline_controller(sc, nominal))
    return nominal, res


def test_constant_actuator_fault_appears_with_its_size(exact_runs):
    nominal, res = exact_runs
    s = MomentumSettings(gain_per_s=25.0)
    m = momentum_residual(nominal, res.y, res.tau_meas, DT, s)
    r = m.torque_residual
    settled = int(1000 + 5 / s.gain_per_s / DT)  # 5/K after the onset: 99 % of the step
    # the exact model leaves the nonlinear terms evaluated at the filtered velocity
    # (C^T qd) and the held torque: measured 0.027 N*m at most, 15 % of the fault
    assert np.max(np.abs(r[0, 300:])) < 0.03
    np.testing.assert_allclose(r[1, settled:, 2], 0.2, atol=0.03)
    assert np.max(np.abs(np.delete(r[1, settled:], 2, axis=1))) < 0.03  # isolated
    # the rise: the velocity filter (16 ms) then the residual's first order (40 ms):
    # at one time constant 1/K it is short of 1 - exp(-1) of the step
    k = int(1000 + 1 / s.gain_per_s / DT)
    assert 0.2 * 0.2 < r[1, k, 2] < 0.2 * (1 - np.exp(-1))


def test_sensor_offset_is_a_one_tick_position_step(exact_runs):
    nominal, res = exact_runs
    m = momentum_residual(nominal, res.y, res.tau_meas, DT)
    d = m.position_step
    step = np.deg2rad(0.015)
    assert d[2, 1000, 4] == pytest.approx(step, rel=0.02)
    assert np.max(np.abs(d[2, 300:1000])) < 0.05 * step
    assert np.max(np.abs(d[0, 300:])) < 0.05 * step


def test_window_statistics_equal_a_direct_loop(exact_runs):
    nominal, res = exact_runs
    m = momentum_residual(nominal, res.y, res.tau_meas, DT)
    run = np.array([0, 1, 2, 1])
    start = np.array([300, 850, 900, 1200])
    T, S = window_statistics(m, run, start, 300, 100)
    for i, (k, s0) in enumerate(zip(run, start)):
        np.testing.assert_allclose(T[i], np.abs(m.torque_residual[k, s0 + 200:s0 + 300].mean(0)))
        np.testing.assert_allclose(S[i], np.abs(m.position_step[k, s0:s0 + 300]).max(0))
    assert np.argmax(T[1]) == 2 and np.argmax(S[2]) == 4
    with pytest.raises(ConfigError, match="start"):
        window_statistics(m, run, np.array([0, 0, 0, 1400]), 300, 100)


def test_settings_refuse_bad_values():
    with pytest.raises(ConfigError, match="gain_per_s"):
        MomentumSettings(gain_per_s=0.0)
    with pytest.raises(ConfigError, match="velocity_cutoff_hz"):
        MomentumSettings(velocity_cutoff_hz=-1.0)
