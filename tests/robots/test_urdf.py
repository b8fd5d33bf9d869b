"""robofdc.robots.load: named robots and URDF files; their dynamics through robofdc's
kernels against Pinocchio's own algorithms on the model as parsed; the refusals."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from robofdc import dynamics as dyn
from robofdc.errors import ConfigError
from robofdc.robots import NAMES, RobotModel, load, puma560, urdf_path

# Kernels and Pinocchio run the same recursions in other frames and orders: float64
# rounding, measured at a few 1e-15 relative to the largest entry (torques of up to
# a few hundred N m, forward dynamics amplified by cond(M)); 1e-9 absolute is the
# accuracy asked of the kernels, far above rounding and far below any physical effect.
ATOL = 1e-9
N_STATES = 64


def random_states(robot: RobotModel, seed: int):
    rng = np.random.default_rng(seed)
    n = robot.n_joints
    q = rng.uniform(robot.q_min, robot.q_max, size=(N_STATES, n))
    qd = rng.uniform(-2.0, 2.0, size=(N_STATES, n))
    qdd = rng.uniform(-5.0, 5.0, size=(N_STATES, n))
    tau = rng.uniform(-20.0, 20.0, size=(N_STATES, n))
    return q, qd, qdd, tau


def against_pinocchio(robot: RobotModel, seed: int) -> dict[str, float]:
    """Largest |kernel - Pinocchio| of each quantity at N_STATES random states.

    Pinocchio's functions on ``robot.pin_model`` (the model as parsed, joints about
    their own axes); friction, which Pinocchio's algorithms leave out, is added to
    its side by the RobotModel convention ``tau = rnea - friction_torque(qd)``.
    """
    model, data, p, n = robot.pin_model, robot.pin_model.createData(), robot.params, robot.n_joints
    err = dict.fromkeys(("rnea", "crba", "aba", "gravity", "C qd", "C^T qd", "fd_aba"), 0.0)
    out, m = np.empty(n), np.empty((n, n))
    for q, qd, qdd, tau in zip(*random_states(robot, seed)):
        friction = robot.friction_torque(qd)
        dyn.inverse_dynamics(p, q, qd, qdd, out)
        ref = pin.rnea(model, data, q, qd, qdd) - friction
        err["rnea"] = max(err["rnea"], np.abs(out - ref).max())
        dyn.mass_matrix(p, q, m)
        ref = pin.crba(model, data, q)
        ref = np.triu(ref) + np.triu(ref, 1).T  # Pinocchio fills the upper triangle
        err["crba"] = max(err["crba"], np.abs(m - ref).max())
        ref = pin.aba(model, data, q, qd, tau + friction)
        dyn.forward_dynamics(p, q, qd, tau, out)
        err["aba"] = max(err["aba"], np.abs(out - ref).max())
        dyn._forward_dynamics_aba(p, q, qd, tau, out)
        err["fd_aba"] = max(err["fd_aba"], np.abs(out - ref).max())
        dyn.gravity_torque(p, q, out)
        ref = pin.computeGeneralizedGravity(model, data, q)
        err["gravity"] = max(err["gravity"], np.abs(out - ref).max())
        c = pin.computeCoriolisMatrix(model, data, q, qd)
        dyn.coriolis_torque(p, q, qd, out)
        err["C qd"] = max(err["C qd"], np.abs(out - c @ qd).max())
        dyn.coriolis_transpose_torque(p, q, qd, out)
        err["C^T qd"] = max(err["C^T qd"], np.abs(out - c.T @ qd).max())
    return err


@pytest.fixture(scope="module", params=["ur5", "ur10", "panda"])
def named(request) -> tuple[str, RobotModel]:
    return request.param, load(request.param)


# ------------------------------------------------------------------------------------- #
# named robots


def test_names():
    assert NAMES == ("puma560", "ur5", "ur10", "panda")


def test_puma560_by_name_is_puma560():
    by_name, direct = load("puma560"), puma560()
    assert by_name.name == direct.name
    for got, want in zip(by_name.params, direct.params):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(("name", "joints"), [
    ("ur5", ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
             "wrist_2_joint", "wrist_3_joint")),
    ("panda", tuple(f"panda_joint{i}" for i in range(1, 8))),
])
def test_named_robot_joints_and_axes(name, joints):
    robot = load(name)
    assert robot.joint_names == joints
    kinds = {robot.pin_model.joints[j].shortname() for j in range(1, robot.n_joints + 1)}
    # the UR arms turn about y and z of their joint frames, the Panda about z
    assert kinds == ({"JointModelRY", "JointModelRZ"} if name == "ur5" else {"JointModelRZ"})


def test_limits_friction_and_armature_come_from_the_urdf(named):
    # the numbers as the file writes them, read here with the standard library
    name, named = named
    root = ET.parse(urdf_path(name)).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    for i, name in enumerate(named.joint_names):
        limit = joints[name].find("limit")
        assert named.q_min[i] == float(limit.get("lower"))
        assert named.q_max[i] == float(limit.get("upper"))
        assert named.qd_max[i] == float(limit.get("velocity"))
        assert named.tau_max[i] == float(limit.get("effort"))
        dynamics = joints[name].find("dynamics")
        assert named.viscous_friction[i] == float(dynamics.get("damping"))
        friction = float(dynamics.get("friction", "0"))
        np.testing.assert_array_equal(named.coulomb_friction[i], [friction, -friction])
    assert named.friction == bool(named.viscous_friction.any() or named.coulomb_friction.any())
    # URDF has no motor inertia: zero, and said so
    assert not named.motor_inertia and not named.pin_model.armature.any()
    np.testing.assert_array_equal(named.params.gravity, [0.0, 0.0, -9.81])


def test_panda_fingers_are_locked_closed():
    robot = load("panda")
    full = pin.buildModelFromUrdf(str(urdf_path("panda")))
    assert full.nv == 9 and robot.n_joints == 7
    # the hand's body carries the fingers at zero opening
    hand = pin.buildReducedModel(full, [full.getJointId("panda_finger_joint1"),
                                        full.getJointId("panda_finger_joint2")],
                                 pin.neutral(full))
    assert robot.pin_model.inertias[7].mass == hand.inertias[7].mass
    assert robot.viscous_friction.tolist() == [0.003] * 7  # the arm's damping, not the fingers'


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_kernels_equal_pinocchio(name):
    errors = against_pinocchio(load(name), seed=21)
    assert max(errors.values()) <= ATOL, errors


def test_ur10_kernels_equal_pinocchio():
    errors = against_pinocchio(load("ur10"), seed=22)
    assert max(errors.values()) <= ATOL, errors


def test_named_robot_is_a_full_robot_model(named):
    _, named = named
    q, qd, _, tau = random_states(named, 23)
    # forward dynamics inverts inverse dynamics through RobotModel (Pinocchio)
    qdd = named.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(named.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-9)
    nominal = named.scaled(mass=1.05, inertia=1.05, friction=False)
    assert not nominal.friction
    np.testing.assert_array_equal(nominal.qd_max, named.qd_max)
    np.testing.assert_array_equal(nominal.tau_max, named.tau_max)


# ------------------------------------------------------------------------------------- #
# a URDF of our own: joint axes of every kind

_LINK = """<link name="{name}"><inertial><origin xyz="{com}" rpy="0.3 -0.2 0.1"/>
  <mass value="{mass}"/>
  <inertia ixx="{i[0]}" iyy="{i[1]}" izz="{i[2]}" ixy="{i[3]}" iyz="{i[4]}" ixz="{i[5]}"/>
</inertial></link>
"""
_JOINT = """<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
  <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}{dynamics}
</joint>
"""
_LIMIT = '<limit lower="-2.5" upper="2.0" effort="{effort}" velocity="3.0"/>'


def write_urdf(path, axes, kinds=None, base_joint=None, dynamics=None, efforts=None):
    """A serial arm of ``len(axes)`` joints with full link inertias, one per axis."""
    rng = np.random.default_rng(31)
    kinds = kinds or ["revolute"] * len(axes)
    parts = ['<robot name="test_arm">\n<link name="base"/>\n']
    parent = "base"
    if base_joint is not None:
        parts.append('<link name="world"/>\n')
        parts.append(f'<joint name="root" type="{base_joint}"><parent link="world"/>'
                     '<child link="base"/></joint>\n')
    for i, (axis, kind) in enumerate(zip(axes, kinds)):
        child = f"link{i + 1}"
        a = rng.normal(size=(3, 3))
        inertia = a @ a.T * 0.05 + 0.02 * np.eye(3)
        parts.append(_LINK.format(name=child, com=" ".join(f"{v:.3f}" for v in rng.uniform(-0.1, 0.1, 3)),
                                  mass=f"{rng.uniform(0.5, 3.0):.3f}",
                                  i=[inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1],
                                     inertia[1, 2], inertia[0, 2]]))
        effort = "20" if efforts is None else efforts[i]
        limit = "" if kind == "continuous" else _LIMIT.format(effort=effort)
        parts.append(_JOINT.format(
            name=f"j{i + 1}", kind=kind, parent=parent, child=child,
            xyz=" ".join(f"{v:.3f}" for v in rng.uniform(-0.3, 0.3, 3)),
            rpy=" ".join(f"{v:.3f}" for v in rng.uniform(-1.5, 1.5, 3)), axis=axis,
            limit=limit, dynamics="" if dynamics is None else dynamics))
        parent = child
    parts.append("</robot>\n")
    path.write_text("".join(parts))
    return path


AXES = ["0.3 -0.4 0.5", "0 0 1", "1 0 0", "0 0 -1", "0 1 0", "-0.2 0.9 0.1"]


def test_unaligned_axes_equal_pinocchio(tmp_path):
    robot = load(write_urdf(tmp_path / "arm.urdf", AXES))
    kinds = [robot.pin_model.joints[j].shortname() for j in range(1, 7)]
    assert kinds == ["JointModelRevoluteUnaligned", "JointModelRZ", "JointModelRX",
                     "JointModelRevoluteUnaligned", "JointModelRY",
                     "JointModelRevoluteUnaligned"]
    assert robot.name == "test_arm" and robot.n_joints == 6
    errors = against_pinocchio(robot, seed=24)
    assert max(errors.values()) <= ATOL, errors


def test_urdf_friction_and_unstated_limits(tmp_path):
    # damping and friction read, as viscous and symmetric Coulomb friction; an effort
    # limit of zero (a file that states none) is no limit
    path = write_urdf(tmp_path / "arm.urdf", AXES[:2], dynamics='<dynamics damping="0.4" friction="1.5"/>',
                      efforts=["0", "7"])
    robot = load(str(path))
    assert robot.friction and not robot.motor_inertia
    np.testing.assert_array_equal(robot.viscous_friction, [0.4, 0.4])
    np.testing.assert_array_equal(robot.coulomb_friction, [[1.5, -1.5], [1.5, -1.5]])
    np.testing.assert_array_equal(robot.tau_max, [np.inf, 7.0])
    np.testing.assert_array_equal(robot.friction_torque([[1.0, -1.0]]), [[-1.9, 1.9]])
    without = load(write_urdf(tmp_path / "bare.urdf", AXES[:2]))
    assert not without.friction
    np.testing.assert_array_equal(without.coulomb_friction, 0.0)


def test_loop_runs_a_urdf_robot(tmp_path):
    # what dynamics through kernels gives inside numba code of other modules: batches
    robot = load(write_urdf(tmp_path / "arm.urdf", AXES))
    q, qd, _, tau = random_states(robot, 25)
    out = np.empty_like(q)
    dyn.forward_dynamics_batch(robot.params, q, qd, tau, out)
    np.testing.assert_allclose(out, robot.forward_dynamics(q, qd, tau), rtol=0, atol=ATOL)


# ------------------------------------------------------------------------------------- #
# refusals: one line, naming the file and the joint


def one_line_error(target, match, capfd=None) -> str:
    with pytest.raises(ConfigError, match=match) as info:
        load(target)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message
    if capfd is not None:  # the parser's own multi-line report is not printed
        assert capfd.readouterr().err == ""
    return message


@pytest.mark.parametrize(("kind", "what", "expected"), [
    ("prismatic", "prismatic", "revolute joints only"),
    ("continuous", "continuous", "revolute joints with position limits"),
    ("planar", "planar", "revolute joints only"),
])
def test_refuses_other_joints(tmp_path, kind, what, expected):
    path = write_urdf(tmp_path / "arm.urdf", AXES[:3], kinds=["revolute", kind, "revolute"])
    one_line_error(path, rf"^robot '.*arm\.urdf': joint 'j2' is {what}; expected {expected}$")


def test_refuses_a_floating_base(tmp_path):
    path = write_urdf(tmp_path / "arm.urdf", AXES[:2], base_joint="floating")
    one_line_error(path, r"^robot '.*arm\.urdf': joint 'root' is floating \(a free-flying "
                         r"base\); expected revolute joints only$")


def test_refuses_a_tree(tmp_path):
    path = write_urdf(tmp_path / "arm.urdf", AXES[:2])
    text = path.read_text().replace("</robot>", _LINK.format(
        name="side", com="0 0 0", mass="1", i=[0.1, 0.1, 0.1, 0, 0, 0]) + _JOINT.format(
        name="j_side", kind="revolute", parent="link1", child="side", xyz="0 0 0", rpy="0 0 0",
        axis="0 0 1", limit=_LIMIT.format(effort=1), dynamics="") + "</robot>")
    path.write_text(text)
    one_line_error(path, r"joint 'j_side' branches off joint 'j1'; expected one serial chain$")


def test_refuses_missing_files_and_unknown_names(tmp_path):
    one_line_error(tmp_path / "nothere.urdf", r"^robot: expected one of puma560, ur5, ur10, "
                                              r"panda or a URDF file, got '.*nothere\.urdf' "
                                              r"\(no such file\)$")
    one_line_error("ur6", r"got 'ur6' \(no such file\)$")
    one_line_error(tmp_path, r"\(no such file\)$")  # a directory is not a URDF file
    with pytest.raises(ConfigError, match=r"^robot: expected one of .*, got 'int'$"):
        load(5)


def test_refuses_malformed_xml(tmp_path, capfd):
    path = write_urdf(tmp_path / "arm.urdf", AXES[:2])
    path.write_text(path.read_text()[:-20])
    message = one_line_error(path, r"^robot '.*arm\.urdf': not well-formed XML \(.*line \d+",
                             capfd)
    assert str(path) in message
    (tmp_path / "empty.urdf").write_text("")
    one_line_error(tmp_path / "empty.urdf", r"not well-formed XML", capfd)


def test_refuses_xml_that_is_not_a_urdf(tmp_path, capfd):
    path = write_urdf(tmp_path / "arm.urdf", AXES[:2])
    path.write_text(path.read_text().replace(_LIMIT.format(effort=20), "", 1))
    one_line_error(path, r"^robot '.*arm\.urdf': not a valid URDF \(Joint \[j1\] is of type "
                         r"REVOLUTE but it does not specify limits\)$", capfd)
    (tmp_path / "other.urdf").write_text("<html><body/></html>")
    one_line_error(tmp_path / "other.urdf", r"^robot '.*other\.urdf': not a valid URDF", capfd)


def test_refuses_a_robot_without_joints(tmp_path):
    (tmp_path / "rigid.urdf").write_text('<robot name="r"><link name="base"/></robot>')
    one_line_error(tmp_path / "rigid.urdf", r"no movable joint; expected 1 to 32 revolute joints$")


def test_lock_names_existing_joints(tmp_path):
    from robofdc.robots import from_urdf
    path = write_urdf(tmp_path / "arm.urdf", AXES[:3], kinds=["revolute", "revolute", "prismatic"])
    robot = from_urdf(path, lock=["j3"])
    assert robot.joint_names == ("j1", "j2")
    with pytest.raises(ConfigError, match=r"^robot '.*arm\.urdf': no joint 'j9' to lock$"):
        from_urdf(path, lock=["j9"])


# ------------------------------------------------------------------------------------- #
# speed and torque limits of RobotModel


def test_limits_default_to_none_stated_and_are_checked():
    robot = puma560()
    assert np.isinf(robot.qd_max).all() and np.isinf(robot.tau_max).all()
    for name, value in (("qd_max", np.zeros(6)), ("tau_max", np.full(6, np.nan)),
                        ("qd_max", np.ones(5))):
        with pytest.raises(ConfigError, match=rf"^{name}: expected positive values"):
            RobotModel(robot.name, robot.pin_model, robot.viscous_friction,
                       robot.coulomb_friction, robot.q_min, robot.q_max, True, True,
                       **{name: value})
    with pytest.raises(ValueError):
        robot.tau_max[0] = 1.0  # read-only
