"""The Unimation PUMA 560, standard Denavit-Hartenberg model.

Parameters are the consensus set of

    P. Corke and B. Armstrong-Helouvry, "A search for consensus among model
    parameters reported for the PUMA 560 robot", Proc. IEEE Int. Conf. Robotics and
    Automation, San Diego, 1994, pp. 1608-1613,

with joint limits from Wang & Chen (IEEE Trans. Robotics and Automation 7(4), 1991),
copied number for number from roboticstoolbox-python 1.5's ``models.DH.Puma560`` (the
reference our tests compare against) so that both give the same dynamics. As there,
the base height includes the pedestal, link 1's mass is zero (Armstrong found none,
and it does not enter the dynamics), and the motor friction and inertia are given on
the motor side of the gearbox. roboticstoolbox is not imported here.
"""

from __future__ import annotations

from math import pi

from robofdc.robots.dh import from_standard_dh
from robofdc.robots.model import RobotModel

__all__ = ["puma560"]

_DEG = pi / 180  # written as in roboticstoolbox, so the limits agree to the last bit
_INCH_M = 0.0254

# Standard DH table: frame i = frame i-1 . Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
D_M = (26.45 * _INCH_M, 0.0, 0.15005, 0.4318, 0.0, 0.0)
A_M = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
ALPHA_RAD = (pi / 2, 0.0, -pi / 2, pi / 2, -pi / 2, 0.0)

LINK_MASS_KG = (0.0, 17.4, 4.8, 0.82, 0.34, 0.09)
# centre of mass in DH link frame i
LINK_COM_M = (
    (0.0, 0.0, 0.0),
    (-0.3638, 0.006, 0.2275),
    (-0.0203, -0.0141, 0.070),
    (0.0, 0.019, 0.0),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.032),
)
# inertia about the centre of mass, axes of DH link frame i, kg m^2, in
# roboticstoolbox's order (Ixx, Iyy, Izz, Ixy, Iyz, Ixz)
LINK_INERTIA_KG_M2 = (
    (0.0, 0.35, 0.0, 0.0, 0.0, 0.0),
    (0.13, 0.524, 0.539, 0.0, 0.0, 0.0),
    (0.066, 0.086, 0.0125, 0.0, 0.0, 0.0),
    (1.8e-3, 1.3e-3, 1.8e-3, 0.0, 0.0, 0.0),
    (0.3e-3, 0.4e-3, 0.3e-3, 0.0, 0.0, 0.0),
    (0.15e-3, 0.15e-3, 0.04e-3, 0.0, 0.0, 0.0),
)

MOTOR_INERTIA_KG_M2 = (200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6)  # Jm, motor side
GEAR_RATIO = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)  # G, motor/joint
MOTOR_VISCOUS_N_M_S_RAD = (1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6)  # B
# Tc, motor side, N m: [term for qd > 0, term for qd < 0], friction -|G| Tc
MOTOR_COULOMB_N_M = (
    (0.395, -0.435),
    (0.126, -0.071),
    (0.132, -0.105),
    (11.2e-3, -16.9e-3),
    (9.26e-3, -14.5e-3),
    (3.96e-3, -10.5e-3),
)
Q_LIMIT_RAD = (
    (-160 * _DEG, 160 * _DEG),
    (-45 * _DEG, 225 * _DEG),
    (-225 * _DEG, 45 * _DEG),
    (-110 * _DEG, 170 * _DEG),
    (-100 * _DEG, 100 * _DEG),
    (-266 * _DEG, 266 * _DEG),
)
GRAVITY_M_S2 = (0.0, 0.0, -9.81)


def puma560(motor_inertia: bool = True, friction: bool = True) -> RobotModel:
    """The PUMA 560 of Corke & Armstrong-Helouvry (1994), as roboticstoolbox's ``Puma560``.

    Parameters
    ----------
    motor_inertia : bool, default True
        Add the reflected rotor inertia ``Jm G^2`` (kg m^2) to the mass matrix, as
        roboticstoolbox does; False gives the rigid-body inertia alone.
    friction : bool, default True
        Model joint friction: viscous ``B G^2`` (N m s/rad) and Coulomb ``Tc |G|``
        (N m), roboticstoolbox's ``Link.friction`` convention; False sets both to zero.

    Returns
    -------
    RobotModel
        Six revolute joints, gravity ``(0, 0, -9.81)`` m/s^2 along the base z axis.

    Examples
    --------
    >>> robot = puma560()
    >>> robot.gravity([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).shape
    (6,)
    """
    gear = [abs(g) for g in GEAR_RATIO]
    armature = [g**2 * jm for jm, g in zip(MOTOR_INERTIA_KG_M2, GEAR_RATIO)]  # as RTB
    viscous = [b * g * g for b, g in zip(MOTOR_VISCOUS_N_M_S_RAD, gear)]
    coulomb = [(tp * g, tn * g) for (tp, tn), g in zip(MOTOR_COULOMB_N_M, gear)]
    return from_standard_dh(
        name="PUMA 560",
        d=D_M,
        a=A_M,
        alpha=ALPHA_RAD,
        mass=LINK_MASS_KG,
        com=LINK_COM_M,
        inertia=LINK_INERTIA_KG_M2,
        armature=armature if motor_inertia else [0.0] * 6,
        viscous_friction=viscous if friction else [0.0] * 6,
        coulomb_friction=coulomb if friction else [(0.0, 0.0)] * 6,
        q_min=[lo for lo, _ in Q_LIMIT_RAD],
        q_max=[hi for _, hi in Q_LIMIT_RAD],
        gravity=GRAVITY_M_S2,
        motor_inertia=motor_inertia,
        friction=friction,
    )
