"""Revolute robots from standard Denavit-Hartenberg tables."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robofdc.errors import bad
from robofdc.robots.model import RobotModel, _fixed, _float_array

__all__ = ["from_standard_dh"]


def _inertia_3x3(name: str, value: object, n: int) -> np.ndarray:
    """Inertia about the COM as ``(n, 3, 3)``, from ``(n, 3, 3)`` or RTB's ``(n, 6)``."""
    arr = _float_array(name, value)
    if arr.shape == (n, 6):
        xx, yy, zz, xy, yz, xz = arr.T
        arr = np.stack(
            [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1),
             np.stack([xz, yz, zz], -1)], -2)
    if arr.shape != (n, 3, 3) or not np.isfinite(arr).all():
        raise bad(name, f"finite array of shape ({n}, 3, 3) or ({n}, 6)", arr.tolist())
    if not np.allclose(arr, arr.transpose(0, 2, 1), rtol=0.0, atol=1e-12):
        raise bad(name, "symmetric matrices", arr.tolist())
    return arr


def _rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def from_standard_dh(
    name: str,
    d: np.ndarray,
    a: np.ndarray,
    alpha: np.ndarray,
    mass: np.ndarray,
    com: np.ndarray,
    inertia: np.ndarray,
    armature: np.ndarray,
    viscous_friction: np.ndarray,
    coulomb_friction: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    gravity: np.ndarray = (0.0, 0.0, -9.81),
    base: np.ndarray | None = None,
    motor_inertia: bool = True,
    friction: bool = True,
) -> RobotModel:
    """Build a revolute robot from a standard Denavit-Hartenberg table.

    Standard DH: ``frame_i = frame_{i-1} Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. Pinocchio
    joint ``i`` is the ``Rz(q_i)`` part, so its placement in joint ``i-1``'s frame is
    the fixed part of link ``i-1``, ``Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1})`` (the base
    transform for the first joint), and link ``i``'s inertia, given in DH frame ``i``,
    is carried into joint ``i``'s frame by ``Tz(d_i) Tx(a_i) Rx(alpha_i)``. Each DH
    frame is also added as a Pinocchio body frame named ``link{i}`` (1-based).

    Parameters
    ----------
    name : str
        Robot name.
    d, a : array_like of shape (n,)
        DH link offsets and lengths, m.
    alpha : array_like of shape (n,)
        DH link twists, rad.
    mass : array_like of shape (n,)
        Link masses, kg.
    com : array_like of shape (n, 3)
        Centres of mass in DH link frames, m.
    inertia : array_like of shape (n, 3, 3) or (n, 6)
        Inertias about the centres of mass, DH link-frame axes, kg m^2; ``(n, 6)`` in
        roboticstoolbox's order ``(Ixx, Iyy, Izz, Ixy, Iyz, Ixz)``.
    armature : array_like of shape (n,)
        Reflected motor inertia ``Jm G^2``, kg m^2.
    viscous_friction : array_like of shape (n,)
        Joint viscous friction, N m s/rad.
    coulomb_friction : array_like of shape (n, 2)
        Joint Coulomb friction ``[for qd > 0, for qd < 0]``, N m, signed as
        :class:`RobotModel` documents.
    q_min, q_max : array_like of shape (n,)
        Joint limits, rad.
    gravity : array_like of shape (3,), default (0, 0, -9.81)
        Gravitational acceleration in the world (base) frame, m/s^2.
    base : array_like of shape (4, 4), optional
        Homogeneous transform of DH frame 0 in the world; identity when omitted.
    motor_inertia, friction : bool
        Flags stored in the :class:`RobotModel` (see there).

    Returns
    -------
    RobotModel
    """
    d = _float_array("d", d)
    n = d.shape[0] if d.ndim == 1 else -1
    if n < 1:
        raise bad("d", "array of shape (n,) with n >= 1", d.tolist())
    d = _fixed("d", d, (n,))
    a = _fixed("a", a, (n,))
    alpha = _fixed("alpha", alpha, (n,))
    mass = _fixed("mass", mass, (n,))
    if (mass < 0).any():
        raise bad("mass", "non-negative masses", mass.tolist())
    com = _fixed("com", com, (n, 3))
    inertia = _inertia_3x3("inertia", inertia, n)
    armature = _fixed("armature", armature, (n,))
    gravity = _fixed("gravity", gravity, (3,))
    base = _fixed("base", np.eye(4) if base is None else base, (4, 4))

    model = pin.Model()
    model.name = name
    model.gravity = pin.Motion(gravity, np.zeros(3))
    placement = pin.SE3(base[:3, :3].copy(), base[:3, 3].copy())
    frame = 0
    for i in range(n):
        joint = model.addJoint(i, pin.JointModelRZ(), placement, f"joint{i + 1}")
        link = pin.SE3(_rx(alpha[i]), np.array([a[i], 0.0, d[i]]))
        lever = link.rotation @ com[i] + link.translation
        rotational = link.rotation @ inertia[i] @ link.rotation.T
        model.appendBodyToJoint(joint, pin.Inertia(mass[i], lever, rotational), pin.SE3.Identity())
        frame = model.addJointFrame(joint, frame)
        frame = model.addBodyFrame(f"link{i + 1}", joint, link, frame)
        placement = link
    model.armature = armature.copy()
    model.lowerPositionLimit = _fixed("q_min", q_min, (n,)).copy()
    model.upperPositionLimit = _fixed("q_max", q_max, (n,)).copy()
    return RobotModel(
        name=name, pin_model=model, viscous_friction=viscous_friction,
        coulomb_friction=coulomb_friction, q_min=q_min, q_max=q_max,
        motor_inertia=motor_inertia, friction=friction,
    )
