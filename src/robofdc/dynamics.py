"""Numba-compiled rigid-body dynamics of serial chains of revolute joints.

The hot path of every simulation, observer and controller loop. A robot is a
:class:`DynamicsParams` tuple of arrays (built once from a ``pinocchio.Model`` with
:meth:`DynamicsParams.from_pinocchio`); every kernel takes it as its first argument,
works on **one** robot and writes into a caller-provided output array, so that other
``numba.njit`` code (observers, controllers, the RK4 integrator) can call the kernels
with ``p`` passed through. The ``*_batch`` functions run the same kernels over
``(N, n)`` arrays with ``numba.prange``; their results equal the single-robot kernels
bit for bit.

Model and conventions (the same as :class:`robofdc.robots.RobotModel` and
roboticstoolbox's ``rne``)::

    M(q) qdd + C(q, qd) qd + g(q) - friction_torque(qd) = tau

- ``M`` includes the reflected motor inertia ``armature`` on its diagonal.
- ``g(q)`` is the torque that gravity *requires* (``rne(q, 0, 0)``).
- ``friction_torque(qd)`` is the torque friction exerts on the joints:
  ``-(viscous * qd + coulomb_pos)`` for ``qd > 0``, ``-(viscous * qd + coulomb_neg)``
  for ``qd < 0`` and ``0`` at ``qd == 0``.

Algorithms: recursive Newton-Euler (inverse dynamics, gravity, ``C qd``), the composite
rigid-body algorithm (mass matrix), a Cholesky factorisation (forward dynamics, which
was measured faster than the articulated-body algorithm for six joints), and an O(n)
momentum recursion for ``C^T qd``. Everything is written with 3x3 rotations and
3-vectors in each joint's own frame, and runs in about 0.6 us for forward dynamics
of the PUMA 560 (``bench/bench_dynamics.py``).

Kernels do not validate their arguments (that is the job of the calling layer, e.g.
:class:`robofdc.robots.RobotModel`): all arrays must be float64 with the documented
shapes, and an output must not alias an input (except in :func:`cholesky_solve`).

The kernels allocate nothing (their scratch is a fixed stack buffer, which caps the
chain at :data:`MAX_JOINTS` joints) and are compiled without Numba's reference
counting, so calling them costs no atomic operations. Callers inside ``prange`` loops
should do the same for speed: a row slice ``q[k]`` taken in a reference-counted
parallel loop increments a reference count shared by all threads (the ``*_batch``
functions run their loops without reference counting).

Joint ``i`` (0-based) rotates about the z axis of its own frame; its frame, at
``q_i = 0``, sits at ``(rot[i], pos[i])`` in the frame of joint ``i - 1`` (the world
for ``i = 0``), as in Pinocchio's ``Model.jointPlacements``. A revolute joint about
any other axis (Pinocchio's ``JointModelRX``, ``JointModelRY``,
``JointModelRevoluteUnaligned``) is brought to this form once, by
:meth:`DynamicsParams.from_pinocchio`: its frame is turned by a constant rotation
``A`` with ``A z = axis`` (a rotation about ``axis`` by ``q`` is ``A Rz(q) A^T``), so
the kernels have one joint model and pay nothing for the others. Revolute-z joints
are taken as they are, number for number.

Why this module is long (over 900 lines): the recursions share their passes and
helpers, and the batches one template, but what remains is in one place on purpose:
a third is numpydoc (every public kernel and :class:`DynamicsParams`), the 3-vector
arithmetic is spelled out on tuples of floats (numpy's small arrays would allocate,
which the kernels must not), and the articulated-body algorithm stays as the measured
alternative and cross-check. Splitting it would mean moving :class:`DynamicsParams` or
the ABA to modules of their own.
"""

from __future__ import annotations

import inspect
import math
from typing import NamedTuple

import llvmlite.ir as llvm_ir
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array

from robofdc.errors import bad

__all__ = [
    "MAX_JOINTS",
    "DynamicsParams",
    "inverse_dynamics",
    "mass_matrix",
    "mass_matrix_bias",
    "gravity_torque",
    "coriolis_torque",
    "coriolis_transpose_torque",
    "friction_torque",
    "forward_dynamics",
    "forward_dynamics_rigid",
    "cholesky_solve",
    "inverse_dynamics_batch",
    "mass_matrix_batch",
    "gravity_torque_batch",
    "coriolis_torque_batch",
    "coriolis_transpose_torque_batch",
    "friction_torque_batch",
    "forward_dynamics_batch",
]


class DynamicsParams(NamedTuple):
    """Dynamic parameters of a serial chain of revolute joints, as float64 arrays.

    All arrays are C-contiguous float64; ``n`` is the number of joints. Build it with
    :meth:`from_pinocchio` rather than by hand; ``_replace`` gives variants (e.g.
    ``p._replace(gravity=np.zeros(3))``). "Joint ``i``'s frame" is the frame in which
    joint ``i`` turns about z: Pinocchio's joint frame for a revolute-z joint, and
    that frame turned so that its z axis is the joint axis for any other (see the
    module notes).

    Attributes
    ----------
    rot : ndarray of shape (n, 3, 3)
        Rotation of joint ``i``'s frame (at ``q_i = 0``) in joint ``i - 1``'s frame.
    pos : ndarray of shape (n, 3)
        Origin of joint ``i``'s frame in joint ``i - 1``'s frame, m.
    mass : ndarray of shape (n,)
        Link masses, kg.
    com : ndarray of shape (n, 3)
        Centre of mass of link ``i`` in joint ``i``'s frame, m.
    inertia : ndarray of shape (n, 3, 3)
        Rotational inertia of link ``i`` about its centre of mass, axes of joint
        ``i``'s frame, kg m^2. Symmetric.
    armature : ndarray of shape (n,)
        Reflected motor (rotor) inertia added to the diagonal of ``M``, kg m^2.
    viscous : ndarray of shape (n,)
        Viscous friction coefficient at the joint, N m s/rad.
    coulomb_pos : ndarray of shape (n,)
        Coulomb friction term for ``qd > 0``, N m, signed (positive for friction
        that opposes motion; friction torque ``-coulomb_pos``).
    coulomb_neg : ndarray of shape (n,)
        Coulomb friction term for ``qd < 0``, N m, signed (negative for friction
        that opposes motion; friction torque ``-coulomb_neg``).
    gravity : ndarray of shape (3,)
        Gravitational acceleration in the world frame, m/s^2 (e.g. ``(0, 0, -9.81)``).
    """

    rot: np.ndarray
    pos: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    viscous: np.ndarray
    coulomb_pos: np.ndarray
    coulomb_neg: np.ndarray
    gravity: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.mass.shape[0])

    @classmethod
    def from_pinocchio(
        cls,
        model: object,
        viscous: np.ndarray | None = None,
        coulomb: np.ndarray | None = None,
    ) -> DynamicsParams:
        """Extract the parameters of a serial revolute chain from a Pinocchio model.

        Parameters
        ----------
        model : pinocchio.Model
            A serial chain (joint ``i`` is the child of joint ``i - 1``) of revolute
            joints: ``JointModelRZ``, ``JointModelRX``, ``JointModelRY`` or
            ``JointModelRevoluteUnaligned`` (e.g. from a URDF). A joint about an axis
            other than its frame's z is turned to one about z (module notes): by an
            exact permutation of axes for ``RX`` and ``RY``, by an orthonormal basis
            with the axis as its z for ``RevoluteUnaligned``; revolute-z joints are
            copied unchanged. ``model.armature`` becomes ``armature`` and
            ``model.gravity.linear`` becomes ``gravity``.
        viscous : array_like of shape (n,), optional
            Viscous friction coefficients, N m s/rad; zero when omitted.
        coulomb : array_like of shape (n, 2), optional
            Coulomb friction terms ``[for qd > 0, for qd < 0]``, N m, signed as
            roboticstoolbox's ``Tc * |G|`` (friction torque ``-coulomb[:, 0]`` for
            ``qd > 0``); zero when omitted.

        Returns
        -------
        DynamicsParams

        Raises
        ------
        robofdc.errors.ConfigError
            For joints that are not revolute with one coordinate, a tree that is not a
            serial chain, more than :data:`MAX_JOINTS` joints, or friction arrays of the
            wrong shape or with non-finite values.
        """
        n = int(model.nv)
        if model.njoints != n + 1 or model.nq != n:
            raise bad("model", "one 1-dof revolute joint per degree of freedom",
                      f"njoints={model.njoints}, nq={model.nq}, nv={n}")
        if not 1 <= n <= MAX_JOINTS:
            raise bad("model.nv", f"1 to {MAX_JOINTS} joints", n)
        rot = np.empty((n, 3, 3))
        pos = np.empty((n, 3))
        mass = np.empty(n)
        com = np.empty((n, 3))
        inertia = np.empty((n, 3, 3))
        parent_turn = None
        for i in range(n):
            turn = _axis_turn(model.joints[i + 1], i + 1)
            if model.parents[i + 1] != i:
                raise bad(f"model.parents[{i + 1}]", f"{i} (a serial chain)",
                          int(model.parents[i + 1]))
            placement = model.jointPlacements[i + 1]
            r, t = placement.rotation, placement.translation
            body = model.inertias[i + 1]
            c, inertia_c = body.lever, body.inertia
            if parent_turn is not None:  # the parent's frame is turned: A_p^T X
                r, t = parent_turn.T @ r, parent_turn.T @ t
            if turn is not None:  # this joint's frame is turned: X A, body in A^T
                r = r @ turn
                c, inertia_c = turn.T @ c, turn.T @ inertia_c @ turn
            rot[i] = r
            pos[i] = t
            mass[i] = body.mass
            com[i] = c
            inertia[i] = inertia_c
            parent_turn = turn
        inertia = 0.5 * (inertia + inertia.transpose(0, 2, 1))
        if model.gravity.angular.any():
            raise bad("model.gravity.angular", "zero", model.gravity.angular.tolist())
        viscous = np.zeros(n) if viscous is None else np.asarray(viscous, dtype=float)
        coulomb = np.zeros((n, 2)) if coulomb is None else np.asarray(coulomb, dtype=float)
        if viscous.shape != (n,) or not np.isfinite(viscous).all():
            raise bad("viscous", f"finite array of shape ({n},)", viscous.tolist())
        if coulomb.shape != (n, 2) or not np.isfinite(coulomb).all():
            raise bad("coulomb", f"finite array of shape ({n}, 2)", coulomb.tolist())
        c = np.ascontiguousarray
        return cls(
            rot=c(rot), pos=c(pos), mass=c(mass), com=c(com), inertia=c(inertia),
            armature=c(np.asarray(model.armature, dtype=float).copy()),
            viscous=c(viscous.copy()), coulomb_pos=c(coulomb[:, 0].copy()),
            coulomb_neg=c(coulomb[:, 1].copy()),
            gravity=c(np.asarray(model.gravity.linear, dtype=float).copy()),
        )


#: Revolute joint models the kernels take, each with the constant rotation ``A`` that
#: turns its frame so that z is its axis (``A z = axis``); None: already about z.
#: Cyclic permutations of the axes, so that turning loses no bit.
_AXIS_TURNS = {
    "JointModelRZ": None,
    "JointModelRX": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    "JointModelRY": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}


def _axis_turn(joint: object, index: int) -> np.ndarray | None:
    """``A`` of :data:`_AXIS_TURNS` for a Pinocchio joint model; for
    ``JointModelRevoluteUnaligned`` an orthonormal basis ``(x, y, axis)``."""
    kind = joint.shortname()
    if kind in _AXIS_TURNS:
        return _AXIS_TURNS[kind]
    if kind != "JointModelRevoluteUnaligned":
        raise bad(f"model.joints[{index}]", "JointModelRZ, JointModelRX, JointModelRY or "
                  "JointModelRevoluteUnaligned (a revolute joint)", kind)
    z = np.asarray(getattr(joint, "extract", lambda: joint)().axis, dtype=float)
    # Pinocchio takes the axis to be a unit vector (and turns by |axis| q if not)
    if not abs(float(np.linalg.norm(z)) - 1.0) <= 1e-12:
        raise bad(f"model.joints[{index}].axis", "a unit vector", z.tolist())
    # x: the world axis farthest from z, made orthogonal to it; y = z x x
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = helper - (helper @ z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


# Public single-robot kernels run without Numba's reference counting (``_nrt=False``):
# every array bound in an NRT function costs an atomic increment and decrement of its
# reference count, ~30 to 100 atomic operations per call here (measured: forward
# dynamics 0.84 us with them, 0.53 us without, single-threaded), and threads sharing
# ``p`` would contend on them. Without NRT a kernel cannot allocate, so its scratch
# lives on the stack (:func:`stack_array`).
_kjit = numba.njit(cache=True, fastmath=False, _nrt=False)
# The batch loops too, so that the row views ``q[k]`` cost no shared atomic operations.
_pjit = numba.njit(cache=True, fastmath=False, parallel=True, _nrt=False)
# Private helpers: the small ones are compiled on their own like the kernels and LLVM
# inlines them (measured: as fast as inlining them at Numba-IR level, and the kernels
# compile in 9 s instead of 14 s). The recursions are inlined at Numba-IR level, so that
# the flags each kernel passes fold away; :func:`_frames` must be, as its scratch
# belongs to the stack frame of its caller.
_ijit = numba.njit(cache=True, fastmath=False, inline="always")

#: Largest number of joints the kernels accept (their scratch is a fixed stack buffer).
MAX_JOINTS = 32

# Scratch layout, one row per joint: E (rotation of joint i in its parent, 9, from
# column 0), the link force and moment (6), the composite rigid-body inertia m, m*c,
# I_origin (10; the C^T qd recursion keeps the link velocity there), then one row of
# the mass matrix (n).
_F = 9
_N = 12
_CM = 15
_CH = 16
_CI = 19
_W = 25
# ABA scratch row: E (9), articulated inertia blocks A (9), B (9), D (9) (3x3,
# row-major), bias force pA (6), velocity product c (6), U (6), d, u
_AA = 9
_AB = 18
_AD = 27
_AP = 36
_AC = 42
_AU = 48
_Ad = 54
_Au = 55
_AW = 56
# one spare row: the ABA keeps a temporary there
_STACK_DOUBLES = (MAX_JOINTS + 1) * max(_W + MAX_JOINTS, _AW)


@intrinsic
def stack_array(typingctx, rows, cols):
    """A C-contiguous float64 ``(rows, cols)`` array in a fixed stack buffer.

    The buffer holds ``_STACK_DOUBLES`` values and is allocated once in the calling
    function's entry block (so it costs nothing per call, also in loops); the
    array has no reference-counted owner and must not outlive the function. For
    kernels compiled without NRT (which cannot allocate), here and in
    :func:`robofdc.observers.network.network_torque`; ``rows * cols`` at most
    ``_STACK_DOUBLES`` (1881).
    """
    arrty = types.Array(types.float64, 2, "C")

    def codegen(context, builder, sig, args):
        intp = context.get_value_type(types.intp)
        buf = cgutils.alloca_once(builder, llvm_ir.DoubleType(),
                                  size=llvm_ir.Constant(intp, _STACK_DOUBLES))
        ary = context.make_array(arrty)(context, builder)
        item = llvm_ir.Constant(intp, 8)
        populate_array(ary, data=buf, shape=[args[0], args[1]],
                       strides=[builder.mul(args[1], item), item],
                       itemsize=item, meminfo=None)
        return ary._getvalue()

    return arrty(types.intp, types.intp), codegen


# --------------------------------------------------------------------------------- #
# 3-vectors as tuples (the compiled code keeps them in registers) and the scratch rows


@_kjit
def _get(a, i, c):
    """``(a[i, c], a[i, c + 1], a[i, c + 2])``."""
    return (a[i, c], a[i, c + 1], a[i, c + 2])


@_kjit
def _xyz(a):
    return (a[0], a[1], a[2])


@_kjit
def _put(a, i, c, v):
    a[i, c] = v[0]
    a[i, c + 1] = v[1]
    a[i, c + 2] = v[2]


@_kjit
def _rot(w, i):
    """``E_i`` (row-major 9-tuple) from scratch row ``i``."""
    return (w[i, 0], w[i, 1], w[i, 2], w[i, 3], w[i, 4], w[i, 5],
            w[i, 6], w[i, 7], w[i, 8])


@_kjit
def _mul(e, v):
    """``E v``."""
    return (e[0] * v[0] + e[1] * v[1] + e[2] * v[2], e[3] * v[0] + e[4] * v[1] + e[5] * v[2],
            e[6] * v[0] + e[7] * v[1] + e[8] * v[2])


@_kjit
def _tmul(e, v):
    """``E^T v``: a parent-frame vector in the child's frame."""
    return (e[0] * v[0] + e[3] * v[1] + e[6] * v[2], e[1] * v[0] + e[4] * v[1] + e[7] * v[2],
            e[2] * v[0] + e[5] * v[1] + e[8] * v[2])


@_kjit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_kjit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_kjit
def _scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@_kjit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_kjit
def _sym(a, i):
    """Symmetric ``a[i]`` (3x3) as ``(xx, yy, zz, xy, yz, xz)`` (upper triangle read)."""
    return (a[i, 0, 0], a[i, 1, 1], a[i, 2, 2], a[i, 0, 1], a[i, 1, 2], a[i, 0, 2])


@_kjit
def _symmul(s, v):
    """``S v`` for ``S`` as from :func:`_sym`."""
    return (s[0] * v[0] + s[3] * v[1] + s[5] * v[2], s[3] * v[0] + s[1] * v[1] + s[4] * v[2],
            s[5] * v[0] + s[4] * v[1] + s[2] * v[2])


@_kjit
def _to_parent(e, r, f, n):
    """Force ``f`` and moment ``n`` (child frame, about its origin) in the parent's frame,
    about the parent's origin; ``r`` is the child's origin in the parent."""
    g = _mul(e, f)
    return g, _add(_mul(e, n), _cross(r, g))


@_kjit
def _velocity(e, r, om, v, qdi):
    """Angular velocity and origin velocity of link ``i`` (own frame) from its parent's."""
    lw = _tmul(e, om)
    return (lw[0], lw[1], lw[2] + qdi), _tmul(e, _add(v, _cross(om, r)))


@_kjit
def _origin_inertia(p, i):
    """Link ``i``'s mass, first moment ``m c`` and rotational inertia about its joint
    origin ``I_c + m (c.c 1 - c c^T)`` (as from :func:`_sym`)."""
    m = p.mass[i]
    cx, cy, cz = _get(p.com, i, 0)
    s = _sym(p.inertia, i)
    return m, (m * cx, m * cy, m * cz), (
        s[0] + m * (cy * cy + cz * cz), s[1] + m * (cx * cx + cz * cz),
        s[2] + m * (cx * cx + cy * cy), s[3] - m * cx * cy, s[4] - m * cy * cz,
        s[5] - m * cx * cz)


# --------------------------------------------------------------------------------- #
# recursions over the scratch rows


@_ijit
def _rotations(p, q, w):
    """Fill ``w[i, 0:9]`` with ``E_i = rot_i Rz(q_i)`` (row-major)."""
    rot = p.rot
    for i in range(q.shape[0]):
        c = math.cos(q[i])
        s = math.sin(q[i])
        for r in range(3):
            r0 = rot[i, r, 0]
            r1 = rot[i, r, 1]
            w[i, 3 * r] = c * r0 + s * r1
            w[i, 3 * r + 1] = c * r1 - s * r0
            w[i, 3 * r + 2] = rot[i, r, 2]


@_ijit
def _frames(p, q, out):
    """Scratch rows with the rotations of :func:`_rotations`, and whether the chain fits
    in them (if not, ``out`` is set to NaN)."""
    n = min(q.shape[0], MAX_JOINTS)
    w = stack_array(n, _W + n)
    if q.shape[0] > MAX_JOINTS:
        out[:] = np.nan
        return w, False
    _rotations(p, q, w)
    return w, True


@_ijit
def _backward(p, w, momentum, out):
    """Tip to base: the force and moment of each subtree (own frame, about its origin),
    summed from the links' in ``w[i, _F]``, ``w[i, _N]``; ``out[i]`` is its z moment
    (RNEA) or, with ``momentum`` (link momenta there, link velocities in ``w[i, _CM]``),
    ``-z . (v x* H)`` (``C^T qd``)."""
    f = nm = (0.0, 0.0, 0.0)
    for i in range(out.shape[0] - 1, -1, -1):
        f = _add(f, _get(w, i, _F))
        nm = _add(nm, _get(w, i, _N))
        if momentum:
            # angular part of v x* H is w x H_n + v x H_f
            out[i] = -(_cross(_get(w, i, _CM), nm)[2] + _cross(_get(w, i, _CM + 3), f)[2])
        else:
            out[i] = nm[2]
        if i > 0:
            f, nm = _to_parent(_rot(w, i), _get(p.pos, i, 0), f, nm)


@_ijit
def _rnea(p, qd, qdd, use_qd, use_qdd, g, w, out):
    """Rigid-body RNEA torque into ``out`` from rotations already in ``w``.

    ``use_qd`` / ``use_qdd`` false mean zero velocity / acceleration (the arrays are
    then not read). ``g`` is the gravitational acceleration (3-tuple). No armature,
    no friction.
    """
    # angular velocity, angular acceleration and linear acceleration of the origin
    # of the current frame, in its own coordinates; gravity enters as an upward
    # acceleration of the base.
    om = d = (0.0, 0.0, 0.0)
    a = (-g[0], -g[1], -g[2])
    for i in range(out.shape[0]):
        e = _rot(w, i)
        r = _get(p.pos, i, 0)
        # acceleration of this joint's origin, parent coordinates
        b = _add(_add(a, _cross(d, r)), _cross(om, _cross(om, r)))
        om = _tmul(e, om)
        d = _tmul(e, d)
        a = _tmul(e, b)
        if use_qd:
            v = qd[i]
            d = (d[0] + om[1] * v, d[1] - om[0] * v, d[2])  # (E^T w_parent) x (z qd)
            om = (om[0], om[1], om[2] + v)
        if use_qdd:
            d = (d[0], d[1], d[2] + qdd[i])
        # Newton-Euler of link i about its centre of mass; moment about the joint
        # origin: I_c dw + w x I_c w + c x F
        c = _get(p.com, i, 0)
        f = _scale(p.mass[i], _add(_add(a, _cross(d, c)), _cross(om, _cross(om, c))))
        s = _sym(p.inertia, i)
        _put(w, i, _F, f)
        _put(w, i, _N, _add(_add(_symmul(s, d), _cross(om, _symmul(s, om))), _cross(c, f)))
    _backward(p, w, False, out)


@_ijit
def _crba(p, w):
    """Rigid-body mass matrix (no armature) into ``w[:, _W:_W + n]``.

    Needs the rotations in ``w``; fills the full symmetric matrix.
    """
    n = w.shape[0]
    for i in range(n):
        m, h, s = _origin_inertia(p, i)
        w[i, _CM] = m
        _put(w, i, _CH, h)
        _put(w, i, _CI, s[:3])
        _put(w, i, _CI + 3, s[3:])
    # composite inertias: add each subtree to its parent
    for i in range(n - 1, 0, -1):
        e0, e1, e2, e3, e4, e5, e6, e7, e8 = e = _rot(w, i)
        m = w[i, _CM]
        ixx, iyy, izz = _get(w, i, _CI)
        ixy, iyz, ixz = _get(w, i, _CI + 3)
        px, py, pz = r = _get(p.pos, i, 0)
        gx, gy, gz = g = _mul(e, _get(w, i, _CH))  # h' = E h
        # T = E I_o, then J = T E^T (upper triangle)
        t0 = e0 * ixx + e1 * ixy + e2 * ixz
        t1 = e0 * ixy + e1 * iyy + e2 * iyz
        t2 = e0 * ixz + e1 * iyz + e2 * izz
        t3 = e3 * ixx + e4 * ixy + e5 * ixz
        t4 = e3 * ixy + e4 * iyy + e5 * iyz
        t5 = e3 * ixz + e4 * iyz + e5 * izz
        t6 = e6 * ixx + e7 * ixy + e8 * ixz
        t7 = e6 * ixy + e7 * iyy + e8 * iyz
        t8 = e6 * ixz + e7 * iyz + e8 * izz
        # parallel-axis shift from the child's origin p to the parent's origin
        s = m * _dot(r, r) + 2.0 * _dot(r, g)
        k = i - 1
        w[k, _CM] += m
        _put(w, k, _CH, _add(_get(w, k, _CH), _add(_scale(m, r), g)))
        w[k, _CI] += (t0 * e0 + t1 * e1 + t2 * e2) + s - m * px * px - 2.0 * px * gx
        w[k, _CI + 1] += (t3 * e3 + t4 * e4 + t5 * e5) + s - m * py * py - 2.0 * py * gy
        w[k, _CI + 2] += (t6 * e6 + t7 * e7 + t8 * e8) + s - m * pz * pz - 2.0 * pz * gz
        w[k, _CI + 3] += (t0 * e3 + t1 * e4 + t2 * e5) - m * px * py - (px * gy + gx * py)
        w[k, _CI + 4] += (t3 * e6 + t4 * e7 + t5 * e8) - m * py * pz - (py * gz + gy * pz)
        w[k, _CI + 5] += (t0 * e6 + t1 * e7 + t2 * e8) - m * px * pz - (px * gz + gx * pz)
    # column i: the wrench that a unit acceleration of joint i needs from the composite
    # of links i..n-1, carried towards the base; its z moment at joint j is M[j, i].
    for i in range(n):
        f = (-w[i, _CH + 1], w[i, _CH], 0.0)
        nm = (w[i, _CI + 5], w[i, _CI + 4], w[i, _CI + 2])
        w[i, _W + i] = nm[2]
        for j in range(i, 0, -1):
            f, nm = _to_parent(_rot(w, j), _get(p.pos, j, 0), f, nm)
            w[j - 1, _W + i] = nm[2]
            w[i, _W + j - 1] = nm[2]


@_kjit
def _friction_at(p, i, v):
    """Friction torque on joint ``i`` at joint velocity ``v`` (rad/s), N m."""
    t = p.viscous[i] * v
    if v > 0.0:
        t += p.coulomb_pos[i]
    elif v < 0.0:
        t += p.coulomb_neg[i]
    return -t


@_ijit
def _cholesky_solve(l, b, out):
    """Solve ``M x = b``, ``M`` SPD given by its lower triangle ``l``, which is
    overwritten (with ``L`` and ``1 / L_jj`` on the diagonal); ``out`` may be ``b``, and
    is NaN if ``M`` is not numerically positive definite."""
    n = b.shape[0]
    for j in range(n):
        s = l[j, j]
        for k in range(j):
            s -= l[j, k] * l[j, k]
        if not s > 0.0:
            out[:] = np.nan
            return
        inv = 1.0 / math.sqrt(s)
        l[j, j] = inv
        for i in range(j + 1, n):
            t = l[i, j]
            for k in range(j):
                t -= l[i, k] * l[j, k]
            l[i, j] = t * inv
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= l[i, k] * out[k]
        out[i] = t * l[i, i]
    for i in range(n - 1, -1, -1):
        t = out[i]
        for k in range(i + 1, n):
            t -= l[k, i] * out[k]
        out[i] = t * l[i, i]


# --------------------------------------------------------------------------------- #
# public single-robot kernels


@_kjit
def inverse_dynamics(p, q, qd, qdd, out):
    """Joint torque for a given motion: ``M qdd + C qd + g - friction_torque(qd)``.

    Equals roboticstoolbox's ``rne(q, qd, qdd)`` (armature and friction included).

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    qdd : ndarray of shape (n,)
        Joint accelerations, rad/s^2.
    out : ndarray of shape (n,)
        Written with the joint torques, N m.
    """
    w, ok = _frames(p, q, out)
    if ok:
        _rnea(p, qd, qdd, True, True, _xyz(p.gravity), w, out)
        for i in range(q.shape[0]):
            out[i] += p.armature[i] * qdd[i] - _friction_at(p, i, qd[i])


@_kjit
def mass_matrix(p, q, out):
    """Joint-space inertia matrix ``M(q)``, armature included.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    out : ndarray of shape (n, n)
        Written with ``M``, kg m^2 (full symmetric matrix).
    """
    w, ok = _frames(p, q, out)
    if ok:
        _crba(p, w)
        for i in range(q.shape[0]):
            for j in range(q.shape[0]):
                out[i, j] = w[i, _W + j]
            out[i, i] += p.armature[i]


@_kjit
def mass_matrix_bias(p, q, qd, m_out, b_out):
    """Mass matrix and bias torque in one pass: ``M(q)`` and ``C(q, qd) qd + g(q)``.

    No friction: what the plant's friction law (:mod:`robofdc.friction`) adds to the
    rigid-body dynamics ``M qdd + b = tau + friction``. One forward and one backward
    recursion plus the composite inertias, the cost of :func:`forward_dynamics`
    without its solve.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters (its friction arrays are not read).
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    m_out : ndarray of shape (n, n)
        Written with ``M``, kg m^2 (full symmetric matrix, armature included).
    b_out : ndarray of shape (n,)
        Written with ``C qd + g``, N m.
    """
    w, ok = _frames(p, q, b_out)
    if ok:
        _rnea(p, qd, qd, True, False, _xyz(p.gravity), w, b_out)
        _crba(p, w)
        for i in range(q.shape[0]):
            for j in range(q.shape[0]):
                m_out[i, j] = w[i, _W + j]
            m_out[i, i] += p.armature[i]


@_kjit
def gravity_torque(p, q, out):
    """Torque that gravity requires at rest, ``g(q)`` (roboticstoolbox ``gravload``).

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    out : ndarray of shape (n,)
        Written with ``g(q)``, N m.
    """
    w, ok = _frames(p, q, out)
    if ok:
        _rnea(p, q, q, False, False, _xyz(p.gravity), w, out)


@_kjit
def coriolis_torque(p, q, qd, out):
    """Coriolis and centrifugal torque ``C(q, qd) qd``.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    out : ndarray of shape (n,)
        Written with ``C qd``, N m.
    """
    w, ok = _frames(p, q, out)
    if ok:
        _rnea(p, qd, qd, True, False, (0.0, 0.0, 0.0), w, out)


@_kjit
def coriolis_transpose_torque(p, q, qd, out):
    """``C(q, qd)^T qd``, the velocity term of the generalized-momentum observer.

    With the Christoffel-consistent ``C`` (``Mdot = C + C^T``), ``C^T qd = dT/dq``
    with ``T = qd^T M qd / 2``. O(n) recursion: with joint twists ``S_k``, link
    spatial velocities ``v_k`` and subtree momenta ``H_k = sum_{i >= k} I_i v_i``,
    ``(C^T qd)_k = -S_k . (v_k x* H_k)``.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    out : ndarray of shape (n,)
        Written with ``C^T qd``, N m.
    """
    w, ok = _frames(p, q, out)
    if not ok:
        return
    # each link's angular and origin velocity (kept in the composite-inertia columns)
    # and its momentum about its origin (in the wrench columns), own coordinates
    om = v = (0.0, 0.0, 0.0)
    for i in range(q.shape[0]):
        om, v = _velocity(_rot(w, i), _get(p.pos, i, 0), om, v, qd[i])
        c = _get(p.com, i, 0)
        f = _scale(p.mass[i], _add(v, _cross(om, c)))
        _put(w, i, _CM, om)
        _put(w, i, _CM + 3, v)
        _put(w, i, _F, f)
        _put(w, i, _N, _add(_symmul(_sym(p.inertia, i), om), _cross(c, f)))
    _backward(p, w, True, out)


@_kjit
def friction_torque(p, qd, out):
    """Torque friction exerts on the joints (roboticstoolbox ``friction``).

    ``-(viscous * qd + coulomb_pos)`` for ``qd > 0``, ``-(viscous * qd + coulomb_neg)``
    for ``qd < 0``, zero at ``qd == 0`` (no stiction).

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    out : ndarray of shape (n,)
        Written with the friction torque, N m.
    """
    for i in range(qd.shape[0]):
        out[i] = _friction_at(p, i, qd[i])


@_kjit
def forward_dynamics(p, q, qd, tau, out):
    """Joint accelerations under torque: ``M^-1 (tau + friction_torque - C qd - g)``.

    Equals roboticstoolbox's ``accel(q, qd, tau)``. Composite rigid-body mass matrix
    and Cholesky solve; ``out`` is NaN if ``M`` is not numerically positive definite.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters.
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    tau : ndarray of shape (n,)
        Applied joint torques, N m.
    out : ndarray of shape (n,)
        Written with the joint accelerations, rad/s^2.
    """
    _forward(p, q, qd, tau, True, out)


@_ijit
def _forward(p, q, qd, tau, friction, out):
    """``M^-1 (tau [+ friction_torque(qd)] - C qd - g)`` (the flag folds away inlined)."""
    w, ok = _frames(p, q, out)
    if not ok:
        return
    _rnea(p, qd, qd, True, False, _xyz(p.gravity), w, out)
    _crba(p, w)
    for i in range(q.shape[0]):
        # tau + friction_torque(qd) - (C qd + g)
        f = _friction_at(p, i, qd[i]) if friction else 0.0
        out[i] = tau[i] + f - out[i]
        w[i, _W + i] += p.armature[i]
    _cholesky_solve(w[:, _W:], out, out)


@_kjit
def forward_dynamics_rigid(p, q, qd, tau, out):
    """Joint accelerations without friction: ``M^-1 (tau - C qd - g)``.

    :func:`forward_dynamics` less its friction term, for integrators that apply a
    friction law of their own (:mod:`robofdc.friction`) at the same cost.

    Parameters
    ----------
    p : DynamicsParams
        Robot parameters (its friction arrays are not read).
    q : ndarray of shape (n,)
        Joint angles, rad.
    qd : ndarray of shape (n,)
        Joint velocities, rad/s.
    tau : ndarray of shape (n,)
        Applied joint torques (friction included, if any), N m.
    out : ndarray of shape (n,)
        Written with the joint accelerations, rad/s^2.
    """
    _forward(p, q, qd, tau, False, out)


@_kjit
def cholesky_solve(m, b, out):
    """Solve ``M x = b`` for symmetric positive definite ``M`` (Cholesky).

    Parameters
    ----------
    m : ndarray of shape (n, n)
        Symmetric positive definite matrix; only its lower triangle is read; not
        modified.
    b : ndarray of shape (n,)
        Right-hand side.
    out : ndarray of shape (n,)
        Written with ``x``; may be ``b`` itself. NaN if ``M`` is not numerically
        positive definite.
    """
    n = b.shape[0]
    if n > MAX_JOINTS:
        out[:] = np.nan
        return
    l = stack_array(n, n)
    for i in range(n):
        for j in range(i + 1):
            l[i, j] = m[i, j]
    _cholesky_solve(l, b, out)


# --------------------------------------------------------------------------------- #
# articulated-body algorithm: kept as the measured alternative to CRBA + Cholesky
# (slower for six joints, see bench/bench_dynamics.py) and as a cross-check.


@_ijit
def _rot_congruence(w, i, src, t):
    """``w[i, src] = E w[i, src] E^T`` for a 3x3 block, ``t`` a 9-vector temporary."""
    for r in range(3):
        for c in range(3):
            t[3 * r + c] = (w[i, 3 * r] * w[i, src + c] + w[i, 3 * r + 1] * w[i, src + 3 + c]
                            + w[i, 3 * r + 2] * w[i, src + 6 + c])
    for r in range(3):
        for c in range(3):
            w[i, src + 3 * r + c] = (t[3 * r] * w[i, 3 * c] + t[3 * r + 1] * w[i, 3 * c + 1]
                                     + t[3 * r + 2] * w[i, 3 * c + 2])


@_kjit
def _forward_dynamics_aba(p, q, qd, tau, out):
    """:func:`forward_dynamics` by Featherstone's articulated-body algorithm."""
    n = q.shape[0]
    if n > MAX_JOINTS:
        out[:] = np.nan
        return
    w = stack_array(n + 1, _AW)
    t = w[n]
    _rotations(p, q, w)
    # pass 1: velocities, velocity-product accelerations, rigid inertias, bias forces
    om = v = (0.0, 0.0, 0.0)
    for i in range(n):
        om, v = _velocity(_rot(w, i), _get(p.pos, i, 0), om, v, qd[i])
        s = qd[i]
        # c = v_i x (S qd_i)
        _put(w, i, _AC, (om[1] * s, -om[0] * s, 0.0))
        _put(w, i, _AC + 3, (v[1] * s, -v[0] * s, 0.0))
        m, h, (ixx, iyy, izz, ixy, iyz, ixz) = _origin_inertia(p, i)
        # A = I_o, B = skew(h), D = m 1
        _put(w, i, _AA, (ixx, ixy, ixz))
        _put(w, i, _AA + 3, (ixy, iyy, iyz))
        _put(w, i, _AA + 6, (ixz, iyz, izz))
        _put(w, i, _AB, (0.0, -h[2], h[1]))
        _put(w, i, _AB + 3, (h[2], 0.0, -h[0]))
        _put(w, i, _AB + 6, (-h[1], h[0], 0.0))
        _put(w, i, _AD, (m, 0.0, 0.0))
        _put(w, i, _AD + 3, (0.0, m, 0.0))
        _put(w, i, _AD + 6, (0.0, 0.0, m))
        # momentum (n_h, f_h) = I v, then pA = v x* (I v)
        nh = _add(_symmul((ixx, iyy, izz, ixy, iyz, ixz), om), _cross(h, v))
        fh = _add(_scale(m, v), _cross(om, h))
        _put(w, i, _AP, _add(_cross(om, nh), _cross(v, fh)))
        _put(w, i, _AP + 3, _cross(om, fh))
    # pass 2: articulated inertias and bias forces, tip to base
    for i in range(n - 1, -1, -1):
        _put(w, i, _AU, (w[i, _AA + 2], w[i, _AA + 5], w[i, _AA + 8]))
        _put(w, i, _AU + 3, _get(w, i, _AB + 6))
        d = w[i, _AA + 8] + p.armature[i]
        u = tau[i] + _friction_at(p, i, qd[i]) - w[i, _AP + 2]
        w[i, _Ad] = d
        w[i, _Au] = u
        if i == 0:
            break
        dinv = 1.0 / d
        # Ia = IA - U U^T / d, in place
        for r in range(3):
            ur = w[i, _AU + r] * dinv
            lr = w[i, _AU + 3 + r] * dinv
            for c in range(3):
                w[i, _AA + 3 * r + c] -= ur * w[i, _AU + c]
                w[i, _AB + 3 * r + c] -= ur * w[i, _AU + 3 + c]
                w[i, _AD + 3 * r + c] -= lr * w[i, _AU + 3 + c]
        # pa = pA + Ia c + U u / d
        ud = u * dinv
        for r in range(3):
            sa = w[i, _AP + r] + w[i, _AU + r] * ud
            sl = w[i, _AP + 3 + r] + w[i, _AU + 3 + r] * ud
            for c in range(3):
                ca = w[i, _AC + c]
                cl = w[i, _AC + 3 + c]
                sa += w[i, _AA + 3 * r + c] * ca + w[i, _AB + 3 * r + c] * cl
                sl += w[i, _AB + 3 * c + r] * ca + w[i, _AD + 3 * r + c] * cl
            w[i, _AP + r] = sa
            w[i, _AP + 3 + r] = sl
        # to the parent: rotate the blocks, then shift the reference point by p
        for block in (_AA, _AB, _AD):
            _rot_congruence(w, i, block, t)
        r = _get(p.pos, i, 0)
        k = i - 1
        # K = B p^ (row j = B[j] x p); A += A_i - K - K^T
        for j in range(3):
            t[3 * j], t[3 * j + 1], t[3 * j + 2] = _cross(_get(w, i, _AB + 3 * j), r)
        for j in range(3):
            for c in range(3):
                w[k, _AA + 3 * j + c] += w[i, _AA + 3 * j + c] - t[3 * j + c] - t[3 * c + j]
        # G = D p^ (row j = D[j] x p); A -= p^ G, B += B_i + p^ D (column-wise), D += D_i
        for j in range(3):
            t[3 * j], t[3 * j + 1], t[3 * j + 2] = _cross(_get(w, i, _AD + 3 * j), r)
        for c in range(3):
            g = _cross(r, (t[c], t[3 + c], t[6 + c]))
            b = _cross(r, (w[i, _AD + c], w[i, _AD + 3 + c], w[i, _AD + 6 + c]))
            for j in range(3):
                w[k, _AA + 3 * j + c] -= g[j]
                w[k, _AB + 3 * j + c] += w[i, _AB + 3 * j + c] + b[j]
                w[k, _AD + 3 * j + c] += w[i, _AD + 3 * j + c]
        f, nm = _to_parent(_rot(w, i), r, _get(w, i, _AP + 3), _get(w, i, _AP))
        _put(w, k, _AP, _add(_get(w, k, _AP), nm))
        _put(w, k, _AP + 3, _add(_get(w, k, _AP + 3), f))
    # pass 3: accelerations, base to tip; gravity as an upward base acceleration
    g = p.gravity
    dw = (0.0, 0.0, 0.0)
    a = (-g[0], -g[1], -g[2])
    for i in range(n):
        e = _rot(w, i)
        # spatial (not classical) acceleration: a_i = X a_parent + c_i
        b = _add(a, _cross(dw, _get(p.pos, i, 0)))
        dw = _add(_tmul(e, dw), _get(w, i, _AC))
        a = _add(_tmul(e, b), _get(w, i, _AC + 3))
        qddi = (w[i, _Au] - (_dot(_get(w, i, _AU), dw) + _dot(_get(w, i, _AU + 3), a))) / w[i, _Ad]
        out[i] = qddi
        dw = (dw[0], dw[1], dw[2] + qddi)


# --------------------------------------------------------------------------------- #
# batches: ``<kernel>_batch(p, q, ..., out)`` runs ``<kernel>(p, q[k], ..., out[k])`` for
# each row k in a prange loop, so each row equals the single-robot kernel bit for bit.
# All come from one template, each compiled as a function of its own that names its
# kernel: one generic loop taking the kernel as an argument (or a closure holding it)
# would put the kernel's dispatcher, whose identity changes with every process, into
# numba's on-disk cache key, and every process would compile the batches again.

_TEMPLATE_AT = inspect.currentframe().f_lineno  # so that numba's messages quote the template
_BATCH_TEMPLATE = """
def {name}_batch(p, {args}, out):
    for k in numba.prange({first}.shape[0]):
        {name}(p, {rows}, out[k])
"""


def _batched(kernel):
    """The batch driver of ``kernel``, documented as ``kernel`` with a leading axis ``N``."""
    name = kernel.__name__
    args = list(inspect.signature(kernel.py_func).parameters)[1:-1]
    source = _BATCH_TEMPLATE.format(name=name, args=", ".join(args), first=args[0],
                                    rows=", ".join(f"{a}[k]" for a in args))
    namespace = {"__name__": __name__, "numba": numba, name: kernel}
    exec(compile("\n" * _TEMPLATE_AT + source, __file__, "exec"), namespace)
    driver = namespace[f"{name}_batch"]
    params = kernel.__doc__[kernel.__doc__.index("Parameters"):]
    driver.__doc__ = (
        f":func:`{name}` for each row ``k``, in parallel: ``out[k]`` from "
        + ", ".join(f"``{a}[k]``" for a in args) + ".\n\n    "
        + params.replace("of shape (n", "of shape (N, n").replace("(N, n,)", "(N, n)"))
    return _pjit(driver)


inverse_dynamics_batch = _batched(inverse_dynamics)
mass_matrix_batch = _batched(mass_matrix)
gravity_torque_batch = _batched(gravity_torque)
coriolis_torque_batch = _batched(coriolis_torque)
coriolis_transpose_torque_batch = _batched(coriolis_transpose_torque)
friction_torque_batch = _batched(friction_torque)
forward_dynamics_batch = _batched(forward_dynamics)
