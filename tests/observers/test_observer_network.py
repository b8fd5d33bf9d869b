"""The torque network (Eq. 13-15): identities, numba == numpy, npz round trip, and that
NHVSO's fault-free residual is lower than HVSO's."""

from __future__ import annotations

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.experiments.simulate import run_scenario
from robofdc.faults import FaultSpec
from robofdc.observers import TorqueNetwork, observer_bank, train_torque_network
from robofdc.observers.network import bipolar_sigmoid, network_torque
from robofdc.scenario import ModelMismatch, Scenario, SimulationSettings, build_models

DT = 1e-3


def test_bipolar_sigmoid_is_eq13_and_eq14():
    x = np.linspace(-8, 8, 101)
    g = bipolar_sigmoid(x)
    np.testing.assert_allclose(g, 2.0 / (1.0 + np.exp(-x)) - 1.0, rtol=0, atol=1e-15)
    h = 1e-6  # central difference, truncation ~h^2
    num = (bipolar_sigmoid(x + h) - bipolar_sigmoid(x - h)) / (2 * h)
    np.testing.assert_allclose(num, (1.0 - g ** 2) / 2.0, rtol=0, atol=1e-9)


def _random_net(seed=0):
    rng = np.random.default_rng(seed)
    return TorqueNetwork(rng.normal(size=24), rng.uniform(0.5, 2, 24), rng.normal(size=(7, 24)),
                         rng.normal(size=7), rng.normal(size=(6, 7)), rng.normal(size=6),
                         rng.normal(size=6), rng.uniform(0.5, 2, 6), np.array([0.02]),
                         -np.full(18, 1.0), np.full(18, 1.0))


def test_numba_network_equals_numpy_and_npz_round_trip(tmp_path):
    net = _random_net()
    rng = np.random.default_rng(1)
    q, qd, tau = rng.normal(size=(50, 6)) * 1.5, rng.normal(size=(50, 6)), rng.normal(size=(50, 6))
    ref = net(q, qd, tau)
    # every input matters (tau included) and out-of-range inputs are clipped alike
    assert np.all(np.abs(net(q, qd, tau + 0.3) - ref) > 0)
    out = np.empty(6)
    for k in range(50):
        network_torque(*net.arrays(), q[k], qd[k], tau[k], out)
        np.testing.assert_allclose(out, ref[k], rtol=1e-13, atol=1e-12)  # summation order
    path = tmp_path / "net.npz"
    net.save(path)
    back = TorqueNetwork.load(path)
    for a, b in zip(net.arrays(), back.arrays()):
        np.testing.assert_array_equal(a, b)
    np.savez(tmp_path / "bad.npz", w1=np.zeros(3))
    with pytest.raises(ConfigError):
        TorqueNetwork.load(tmp_path / "bad.npz")


def test_network_lowers_fault_free_residual_and_keeps_the_fault():
    # the paper's scaled model (no friction): what the network has to learn
    scaled = ModelMismatch(source="scaled")
    sc = Scenario(simulation=SimulationSettings(duration_s=2.0, runs=3, seed=21), model=scaled)
    train = run_scenario(sc)  # fault kind "none" (default)
    nominal = build_models(sc)[1]
    net = train_torque_network(nominal, train.y, train.tau_meas, DT, hidden=16, seed=0,
                               max_iter=200, stride=8)
    test_sc = Scenario(simulation=SimulationSettings(duration_s=2.0, runs=2, seed=99),
                       model=scaled)
    normal = run_scenario(test_sc)
    faulty = run_scenario(test_sc, fault=FaultSpec(kind="actuator", joint=(2,), onset_s=1.0))
    bank = observer_bank(nominal, net)
    late = slice(1100, None)
    rms = {}
    for name in ("HVSO", "NHVSO"):
        out = bank[name].run(normal.y, normal.tau_meas, DT)
        rms[name] = np.sqrt(np.mean(out.torque_residual[:, late] ** 2, axis=(0, 1)))
    # measured: joint-1 torque-residual rms drops from ~25 N*m (unmodelled friction) to
    # ~0.2-0.5 N*m; 10x on the three big joints is a loose bound for this small network
    assert np.all(rms["NHVSO"][:3] < rms["HVSO"][:3] / 10.0), rms
    assert np.all(rms["NHVSO"] < rms["HVSO"]), rms
    # trained on fault-free runs only: the 0.2 N*m step stays in the torque residual
    n_out = bank["NHVSO"].run(normal.y, normal.tau_meas, DT)
    f_out = bank["NHVSO"].run(faulty.y, faulty.tau_meas, DT)
    step = (f_out.torque_residual[:, late, 1] - n_out.torque_residual[:, late, 1]).mean()
    # the faulty and normal runs share the noise: their difference is the fault response
    # (0.2 N*m, less what the closed loop and the 5 % mass error redistribute)
    assert 0.15 < step < 0.25, step


def test_validation_keeps_the_network_only_where_it_predicts_held_out_runs():
    """``validation``: joints whose held-out target the network predicts no better than
    zero get tau_nn = 0. On the scaled model (no friction) the network has 25 N*m of
    Coulomb friction to learn on joint 1 and is kept there; on the plant itself (nothing
    to learn: the target is derivative noise) the wrist joints' networks are dropped."""
    from robofdc.observers.network import training_set
    scaled = ModelMismatch(source="scaled")
    sc = Scenario(simulation=SimulationSettings(duration_s=2.0, runs=4, seed=21), model=scaled)
    train = run_scenario(sc)
    plant, nominal = build_models(sc)
    kw = dict(hidden=16, seed=0, max_iter=200, stride=8)
    kept = train_torque_network(nominal, train.y, train.tau_meas, DT, validation=0.25, **kw)
    on = np.any(kept.w2 != 0.0, axis=1)
    assert on[0], "joint 1's friction is learned"
    perfect = train_torque_network(plant, train.y, train.tau_meas, DT, validation=0.25, **kw)
    off = ~np.any(perfect.w2 != 0.0, axis=1)
    assert off.any()
    # a dropped joint's output is exactly zero; the held-out run decides: its target is
    # predicted better than zero on every kept joint
    x, t = training_set(plant, train.y[-1:], train.tau_meas[-1:], DT, window_s=0.05,
                        v_sign=0.01, skip_s=0.3, stride=8)
    n = 6
    pred = perfect(x[:, :n], x[:, n:2 * n], x[:, 3 * n:])
    assert np.all(pred[:, off] == 0.0)
    assert np.all(np.mean((t - pred) ** 2, 0)[~off] < np.mean(t ** 2, 0)[~off])
    with pytest.raises(ConfigError, match="validation"):
        train_torque_network(nominal, train.y, train.tau_meas, DT, validation=1.0, **kw)
