"""robofdc.robots: the PUMA 560 RobotModel against roboticstoolbox, identities, errors.

The reference numbers come from roboticstoolbox-python's ``Puma560`` through
``tools/make_reference_rtb.py`` (stored in ``tests/data/puma560_rtb_reference.npz``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robofdc.errors import ConfigError
from robofdc.robots import RobotModel, from_standard_dh, puma560

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "puma560_rtb_reference.npz"

# RobotModel (Pinocchio) and roboticstoolbox compute the same sums in a different
# order; with torques up to ~100 N m and inertias ~5 kg m^2 the measured differences
# are ~2e-14. 1e-9 leaves room for other BLAS/compilers and is far below any effect.
RTB_ATOL = 1e-9

QUANTITIES = ("rne", "inertia", "coriolis", "gravload", "friction", "accel")


@pytest.fixture(scope="module")
def ref() -> dict[str, np.ndarray]:
    with np.load(REFERENCE, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def full() -> RobotModel:
    return puma560()


@pytest.fixture(scope="module")
def rigid() -> RobotModel:
    return puma560(motor_inertia=False, friction=False)


def _ours(robot: RobotModel, ref: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    q, qd, qdd, tau = ref["q"], ref["qd"], ref["qdd"], ref["tau"]
    return {
        "rne": robot.inverse_dynamics(q, qd, qdd),
        "inertia": robot.mass_matrix(q),
        "coriolis": robot.coriolis(q, qd),
        "gravload": robot.gravity(q),
        "friction": robot.friction_torque(qd),
        "accel": robot.forward_dynamics(q, qd, tau),
    }


def test_reference_file_records_its_origin(ref):
    assert str(ref["script"]) == "tools/make_reference_rtb.py"
    assert int(ref["seed"]) > 0
    assert str(ref["roboticstoolbox_version"])
    assert ref["q"].shape == (50, 6)


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("variant", ["full", "rigid"])
def test_matches_roboticstoolbox(variant, quantity, ref, full, rigid):
    robot = full if variant == "full" else rigid
    got = _ours(robot, ref)[quantity]
    np.testing.assert_allclose(got, ref[f"{variant}_{quantity}"], rtol=0.0, atol=RTB_ATOL)


@pytest.mark.parametrize("variant", ["full", "rigid"])
def test_accel_torque_residual(variant, ref, full, rigid):
    # The rigid model has cond(M) ~1e5 and |qdd| up to ~5e5 rad/s^2, so agreement of
    # qdd itself is limited by conditioning; the torque residual M (qdd - qdd_rtb)
    # is the well-conditioned measure (measured ~2e-13 N m).
    robot = full if variant == "full" else rigid
    dq = robot.forward_dynamics(ref["q"], ref["qd"], ref["tau"]) - ref[f"{variant}_accel"]
    residual = np.einsum("kij,kj->ki", robot.mass_matrix(ref["q"]), dq)
    np.testing.assert_allclose(residual, 0.0, rtol=0.0, atol=RTB_ATOL)


def test_gravity_and_coriolis_independent_of_motor_and_friction(ref, full, rigid):
    np.testing.assert_array_equal(ref["full_gravload"], ref["rigid_gravload"])
    np.testing.assert_allclose(full.gravity(ref["q"]), rigid.gravity(ref["q"]), rtol=0, atol=0)
    np.testing.assert_allclose(full.coriolis(ref["q"], ref["qd"]),
                               rigid.coriolis(ref["q"], ref["qd"]), rtol=0, atol=0)


def test_parameters_in_si_and_rtb_conventions(full, rigid):
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    # same formula as roboticstoolbox (G**2 * Jm), so exactly equal
    np.testing.assert_array_equal(full.pin_model.armature, gear**2 * jm)
    assert full.coulomb_friction[0, 0] > 0 > full.coulomb_friction[0, 1]
    np.testing.assert_allclose(full.coulomb_friction[0], np.array([0.395, -0.435]) * 62.6111,
                               rtol=1e-15)
    np.testing.assert_allclose(full.viscous_friction[1], 0.817e-3 * 107.815**2, rtol=1e-15)
    np.testing.assert_array_equal(rigid.pin_model.armature, 0.0)
    np.testing.assert_array_equal(rigid.viscous_friction, 0.0)
    np.testing.assert_array_equal(rigid.coulomb_friction, 0.0)
    np.testing.assert_allclose(np.rad2deg(full.q_min), [-160, -45, -225, -110, -100, -266])
    np.testing.assert_allclose(np.rad2deg(full.q_max), [160, 225, 45, 170, 100, 266])
    np.testing.assert_array_equal(full.pin_model.gravity.linear, [0.0, 0.0, -9.81])
    assert full.n_joints == 6 and full.motor_inertia and full.friction
    assert not rigid.motor_inertia and not rigid.friction
    assert full.name == "PUMA 560"


def test_friction_convention():
    robot = puma560()
    qd = np.array([1.0, -1.0, 0.0, 2.0, -0.5, 0.0])
    f = robot.friction_torque(qd)
    v, c = robot.viscous_friction, robot.coulomb_friction
    # friction opposes motion, Coulomb term by the sign of qd, none at rest
    np.testing.assert_allclose(f[0], -(v[0] + c[0, 0]), rtol=1e-15)
    np.testing.assert_allclose(f[1], -(-v[1] + c[1, 1]), rtol=1e-15)
    assert f[2] == 0.0 and f[5] == 0.0
    assert np.all(f[qd > 0] < 0) and np.all(f[qd < 0] > 0)


def test_dh_frames_are_body_frames():
    # body frame 'link6' is DH frame 6: compare with the product of the standard DH
    # link transforms A_i = Rz(q) Tz(d) Tx(a) Rx(alpha), written out here
    robot = puma560()
    model = robot.pin_model
    data = model.createData()
    q = np.array([0.1, -0.4, 0.7, 0.2, -0.3, 0.5])
    pin.framesForwardKinematics(model, data, q)
    from robofdc.robots.puma560 import A_M, ALPHA_RAD, D_M

    t = np.eye(4)
    for qi, d, a, al in zip(q, D_M, A_M, ALPHA_RAD):
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        t = t @ np.array([[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    frame = data.oMf[model.getFrameId("link6")]
    # a product of six 4x4 matrices of size ~1: rounding ~1e-15
    np.testing.assert_allclose(frame.homogeneous, t, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------- #
# identities


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(12345)
    robot = puma560()
    q = rng.uniform(robot.q_min, robot.q_max, size=(20, 6))
    qd = rng.uniform(-2.0, 2.0, size=(20, 6))
    qdd = rng.uniform(-5.0, 5.0, size=(20, 6))
    return q, qd, qdd


@pytest.mark.parametrize("variant", [(True, True), (False, False), (True, False)])
def test_mass_matrix_symmetric_positive_definite(variant, states):
    robot = puma560(*variant)
    m = robot.mass_matrix(states[0])
    np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
    assert np.linalg.eigvalsh(m).min() > 0.0


@pytest.mark.parametrize("variant", [(True, True), (False, False)])
def test_forward_inverts_inverse(variant, states):
    robot = puma560(*variant)
    q, qd, qdd = states
    tau = robot.inverse_dynamics(q, qd, qdd)
    # ~1e-15 relative rounding amplified by cond(M) (~1e5 for the rigid model)
    np.testing.assert_allclose(robot.forward_dynamics(q, qd, tau), qdd, rtol=0, atol=1e-8)


def test_inverse_dynamics_decomposes(states):
    robot = puma560()
    q, qd, qdd = states
    m, c, g, f = (robot.mass_matrix(q), robot.coriolis(q, qd), robot.gravity(q),
                  robot.friction_torque(qd))
    expected = (np.einsum("kij,kj->ki", m, qdd) + np.einsum("kij,kj->ki", c, qd) + g - f)
    # torques ~100 N m, float64 rounding of two evaluation orders
    np.testing.assert_allclose(robot.inverse_dynamics(q, qd, qdd), expected, rtol=0, atol=1e-11)


def test_zero_gravity_zero_torque_at_rest_stays_at_rest():
    robot = puma560(friction=False)
    model = robot.pin_model.copy()
    model.gravity = pin.Motion.Zero()
    free = RobotModel(robot.name, model, robot.viscous_friction, robot.coulomb_friction,
                      robot.q_min, robot.q_max, robot.motor_inertia, robot.friction)
    q = np.random.default_rng(3).uniform(robot.q_min, robot.q_max, size=(5, 6))
    qdd = free.forward_dynamics(q, np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(qdd, 0.0)


def test_mdot_minus_2c_is_skew(states):
    robot = puma560()
    q, qd, _ = states
    h = 1e-6  # central difference: error O(h^2 |M'''|) ~1e-12, rounding ~eps/h ~1e-10
    mdot = (robot.mass_matrix(q + h * qd) - robot.mass_matrix(q - h * qd)) / (2 * h)
    s = mdot - 2 * robot.coriolis(q, qd)
    np.testing.assert_allclose(s, -np.swapaxes(s, -1, -2), rtol=0, atol=1e-8)


@pytest.mark.parametrize("shape", [(), (1,), (4,), (2, 3)])
def test_batch_shapes(shape, full):
    rng = np.random.default_rng(7)
    q, qd, x = (rng.uniform(-1, 1, size=shape + (6,)) for _ in range(3))
    assert full.mass_matrix(q).shape == shape + (6, 6)
    assert full.coriolis(q, qd).shape == shape + (6, 6)
    assert full.gravity(q).shape == shape + (6,)
    assert full.friction_torque(qd).shape == shape + (6,)
    assert full.inverse_dynamics(q, qd, x).shape == shape + (6,)
    assert full.forward_dynamics(q, qd, x).shape == shape + (6,)
    # each batch element equals the one-state call
    flat = full.forward_dynamics(q, qd, x).reshape(-1, 6)
    for k, (a, b, c) in enumerate(zip(q.reshape(-1, 6), qd.reshape(-1, 6), x.reshape(-1, 6))):
        np.testing.assert_array_equal(flat[k], full.forward_dynamics(a, b, c))


def test_broadcasting(full):
    # (2, 1, 6) configurations x (3, 6) velocities x one torque: each element is the
    # one-state call on the broadcast operands (same Pinocchio call: bit-identical)
    rng = np.random.default_rng(8)
    q = rng.uniform(-1, 1, (2, 1, 6))
    qd = rng.uniform(-1, 1, (3, 6))
    tau = rng.uniform(-5, 5, 6)
    qdd = full.forward_dynamics(q, qd, tau)
    trq = full.inverse_dynamics(q, qd, tau)
    assert qdd.shape == trq.shape == (2, 3, 6)
    for a in range(2):
        for b in range(3):
            np.testing.assert_array_equal(qdd[a, b], full.forward_dynamics(q[a, 0], qd[b], tau))
            np.testing.assert_array_equal(trq[a, b], full.inverse_dynamics(q[a, 0], qd[b], tau))
    assert not np.allclose(qdd[0, 0], qdd[0, 1]) and not np.allclose(qdd[0, 0], qdd[1, 0])


# ------------------------------------------------------------------------------------- #
# scaled models


def test_scaled_identity_is_equal(full, states):
    # a new model (its own Pinocchio model: scaling one never touches the other) with
    # the same parameters and the same dynamics, to the bit
    same = full.scaled()
    assert same is not full and same.pin_model is not full.pin_model
    for name, a, b in zip(full.params._fields, same.params, full.params):
        np.testing.assert_array_equal(a, b, err_msg=name)
    np.testing.assert_array_equal(same.pin_model.armature, full.pin_model.armature)
    np.testing.assert_array_equal(same.viscous_friction, full.viscous_friction)
    np.testing.assert_array_equal(same.coulomb_friction, full.coulomb_friction)
    assert same.friction == full.friction
    q, qd, qdd = states
    np.testing.assert_array_equal(same.inverse_dynamics(q, qd, qdd),
                                  full.inverse_dynamics(q, qd, qdd))
    np.testing.assert_array_equal(same.mass_matrix(q), full.mass_matrix(q))
    np.testing.assert_array_equal(same.friction_torque(qd), full.friction_torque(qd))
    np.testing.assert_array_equal(same.forward_dynamics(q, qd, qdd),
                                  full.forward_dynamics(q, qd, qdd))


def test_scaled_scales_each_term(rigid, full, states):
    q, qd, qdd = states
    # gravity and C are linear in the masses and inertias: scaling both by 2 doubles
    # them (up to rounding of ~100 N m torques)
    two = rigid.scaled(mass=2.0, inertia=2.0)
    np.testing.assert_allclose(two.gravity(q), 2 * rigid.gravity(q), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(two.mass_matrix(q), 2 * rigid.mass_matrix(q), rtol=1e-13,
                               atol=1e-13)
    arm = full.scaled(armature=0.5)
    dm = full.mass_matrix(q) - arm.mass_matrix(q)
    np.testing.assert_allclose(dm, np.broadcast_to(np.diag(0.5 * full.pin_model.armature),
                                                   dm.shape), rtol=1e-12, atol=1e-12)
    fr = full.scaled(viscous_friction=np.full(6, 3.0), coulomb_friction=0.5)
    np.testing.assert_allclose(fr.viscous_friction, 3.0 * full.viscous_friction)
    np.testing.assert_allclose(fr.coulomb_friction, 0.5 * full.coulomb_friction)
    off = full.scaled(friction=False)
    assert not off.friction
    np.testing.assert_array_equal(off.friction_torque(qd), 0.0)
    # the original is unchanged
    np.testing.assert_array_equal(full.pin_model.armature, puma560().pin_model.armature)


def test_scaled_per_joint_mass(rigid):
    s = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 3.0])
    scaled = rigid.scaled(mass=s)
    assert scaled.pin_model.inertias[6].mass == pytest.approx(3 * 0.09, rel=1e-15)
    np.testing.assert_array_equal(scaled.pin_model.inertias[6].lever,
                                  rigid.pin_model.inertias[6].lever)
    np.testing.assert_allclose(scaled.params.mass, rigid.params.mass * s, rtol=1e-15)


# ------------------------------------------------------------------------------------- #
# bad input


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mass": 0.0}, "mass"),
        ({"inertia": -1.0}, "inertia"),
        ({"armature": np.nan}, "armature"),
        ({"viscous_friction": np.ones(5)}, "viscous_friction"),
        ({"coulomb_friction": "big"}, "coulomb_friction"),
        ({"friction": "yes"}, "friction"),
    ],
)
def test_scaled_rejects_bad_factors(kwargs, name, full):
    with pytest.raises(ConfigError, match=rf"^{name}: expected") as info:
        full.scaled(**kwargs)
    assert "\n" not in str(info.value)


def test_scaled_cannot_add_friction(rigid):
    with pytest.raises(ConfigError, match="^friction: expected"):
        rigid.scaled(friction=True)


@pytest.mark.parametrize(
    ("method", "args", "name"),
    [
        ("mass_matrix", (np.zeros(5),), "q"),
        ("mass_matrix", (np.zeros((2, 7)),), "q"),
        ("gravity", (1.0,), "q"),
        ("gravity", (np.full(6, np.nan),), "q"),
        ("coriolis", (np.zeros(6), np.array([0, 0, 0, np.inf, 0, 0])), "qd"),
        ("friction_torque", (np.zeros((3, 5)),), "qd"),
        ("inverse_dynamics", (np.zeros(6), np.zeros(6), np.full(6, np.nan)), "qdd"),
        ("forward_dynamics", (np.zeros(6), np.zeros(6), "tau"), "tau"),
        ("forward_dynamics", (np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6)), "q, qd, tau"),
    ],
)
def test_methods_reject_bad_input(method, args, name, full):
    with pytest.raises(ConfigError, match=rf"^{name}: expected") as info:
        getattr(full, method)(*args)
    assert "\n" not in str(info.value)


def test_constructor_rejects_inconsistent_flags(full):
    m = full.pin_model
    with pytest.raises(ConfigError, match="^pin_model.armature: expected"):
        RobotModel("x", m, np.zeros(6), np.zeros((6, 2)), full.q_min, full.q_max, False, False)
    with pytest.raises(ConfigError, match="^friction: expected"):
        RobotModel("x", m, full.viscous_friction, full.coulomb_friction, full.q_min,
                   full.q_max, True, False)
    with pytest.raises(ConfigError, match="^q_max: expected"):
        RobotModel("x", m, np.zeros(6), np.zeros((6, 2)), full.q_max, full.q_min, True, False)
    with pytest.raises(ConfigError, match="^coulomb_friction: expected"):
        RobotModel("x", m, np.zeros(6), np.zeros(6), full.q_min, full.q_max, True, False)
    with pytest.raises(ConfigError, match="^pin_model: expected"):
        RobotModel("x", "model", np.zeros(6), np.zeros((6, 2)), full.q_min, full.q_max,
                   True, False)


def test_from_standard_dh_rejects_bad_tables():
    good = dict(name="r", d=[0.1], a=[0.2], alpha=[0.0], mass=[1.0], com=[[0, 0, 0]],
                inertia=[[1, 1, 1, 0, 0, 0]], armature=[0.0], viscous_friction=[0.0],
                coulomb_friction=[[0.0, 0.0]], q_min=[-1.0], q_max=[1.0])
    assert from_standard_dh(**good).n_joints == 1
    for key, value in [("a", [0.1, 0.2]), ("mass", [-1.0]), ("com", [[0, 0]]),
                       ("inertia", [[1, 2, 3, 4]]), ("d", 3.0)]:
        with pytest.raises(ConfigError, match=rf"^{key}: expected"):
            from_standard_dh(**{**good, key: value})


def test_package_does_not_import_roboticstoolbox():
    code = ("import sys, robofdc.robots, robofdc.dynamics; "
            "sys.exit('roboticstoolbox' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
