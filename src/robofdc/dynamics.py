"""Numba-compiled rigid-body dynamics of serial chains of revolute-z joints.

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
for ``i = 0``), as in Pinocchio's ``Model.jointPlacements``.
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
    "gravity_torque",
    "coriolis_torque",
    "coriolis_transpose_torque",
    "friction_torque",
    "forward_dynamics",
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
    """Dynamic parameters of a serial chain of revolute-z joints, as float64 arrays.

    All arrays are C-contiguous float64; ``n`` is the number of joints. Build it with
    :meth:`from_pinocchio` rather than by hand; ``_replace`` gives variants (e.g.
    ``p._replace(gravity=np.zeros(3))``).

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
        """Extract the parameters of a serial revolute-z chain from a Pinocchio model.

        Parameters
        ----------
        model : pinocchio.Model
            A serial chain (joint ``i`` is the child of joint ``i - 1``) of
            ``JointModelRZ`` joints, e.g. built from a URDF whose joint axes are the
            z axes of their frames. ``model.armature`` becomes ``armature`` and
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
            For joints other than revolute-z, a tree that is not a serial chain, more
            than :data:`MAX_JOINTS` joints, or friction arrays of the wrong shape or
            with non-finite values.
        """
        n = int(model.nv)
        if model.njoints != n + 1 or model.nq != n:
            raise bad("model", "one 1-dof revolute-z joint per degree of freedom",
                      f"njoints={model.njoints}, nq={model.nq}, nv={n}")
        if not 1 <= n <= MAX_JOINTS:
            raise bad("model.nv", f"1 to {MAX_JOINTS} joints", n)
        rot = np.empty((n, 3, 3))
        pos = np.empty((n, 3))
        mass = np.empty(n)
        com = np.empty((n, 3))
        inertia = np.empty((n, 3, 3))
        for i in range(n):
            joint = model.joints[i + 1]
            if joint.shortname() != "JointModelRZ":
                raise bad(f"model.joints[{i + 1}]", "JointModelRZ", joint.shortname())
            if model.parents[i + 1] != i:
                raise bad(f"model.parents[{i + 1}]", f"{i} (a serial chain)",
                          int(model.parents[i + 1]))
            placement = model.jointPlacements[i + 1]
            rot[i] = placement.rotation
            pos[i] = placement.translation
            body = model.inertias[i + 1]
            mass[i] = body.mass
            com[i] = body.lever
            inertia[i] = body.inertia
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


# Public single-robot kernels run without Numba's reference counting (``_nrt=False``):
# every array bound in an NRT function costs an atomic increment and decrement of its
# reference count, ~30 to 100 atomic operations per call here (measured: forward
# dynamics 0.84 us with them, 0.53 us without, single-threaded), and threads sharing
# ``p`` would contend on them. Without NRT a kernel cannot allocate, so its scratch
# lives on the stack (:func:`_stack_array`).
_kjit = numba.njit(cache=True, fastmath=False, _nrt=False)
# The batch loops too, so that the row views ``q[k]`` cost no shared atomic operations.
_pjit = numba.njit(cache=True, fastmath=False, parallel=True, _nrt=False)
# Private helpers are inlined at Numba-IR level, so that they too run without
# reference counting inside the kernels.
_ijit = numba.njit(cache=True, fastmath=False, inline="always")

#: Largest number of joints the kernels accept (their scratch is a fixed stack buffer).
MAX_JOINTS = 32

# Scratch layout, one row per joint: E (rotation of joint i in its parent, 9, from
# column 0), the
# RNEA force and moment (6), the composite rigid-body inertia m, m*c, I_origin (10),
# then one row of the mass matrix (n).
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
def _stack_array(typingctx, rows, cols):
    """A C-contiguous float64 ``(rows, cols)`` array in a fixed stack buffer.

    The buffer holds ``_STACK_DOUBLES`` values and is allocated once in the calling
    function's entry block (so it costs nothing per call, also in loops); the
    array has no reference-counted owner and must not outlive the function.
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


@_ijit
def _scratch(n):
    return _stack_array(n, _W + n)


@_ijit
def _fill_nan(out):
    for i in range(out.shape[0]):
        out[i] = np.nan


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
def _rnea(p, qd, qdd, use_qd, use_qdd, gx, gy, gz, w, out):
    """Rigid-body RNEA torque into ``out`` from rotations already in ``w``.

    ``use_qd`` / ``use_qdd`` false mean zero velocity / acceleration (the arrays are
    then not read). ``(gx, gy, gz)`` is the gravitational acceleration. No armature,
    no friction.
    """
    n = out.shape[0]
    mass = p.mass
    com = p.com
    inertia = p.inertia
    pos = p.pos
    # angular velocity, angular acceleration and linear acceleration of the origin
    # of the current frame, in its own coordinates; gravity enters as an upward
    # acceleration of the base.
    wx = wy = wz = 0.0
    dx = dy = dz = 0.0
    ax = -gx
    ay = -gy
    az = -gz
    for i in range(n):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        # acceleration of this joint's origin, parent coordinates
        tx = wy * pz - wz * py
        ty = wz * px - wx * pz
        tz = wx * py - wy * px
        bx = ax + (dy * pz - dz * py) + (wy * tz - wz * ty)
        by = ay + (dz * px - dx * pz) + (wz * tx - wx * tz)
        bz = az + (dx * py - dy * px) + (wx * ty - wy * tx)
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        # into this joint's coordinates: x_i = E^T x_parent
        lwx = e0 * wx + e3 * wy + e6 * wz
        lwy = e1 * wx + e4 * wy + e7 * wz
        lwz = e2 * wx + e5 * wy + e8 * wz
        ldx = e0 * dx + e3 * dy + e6 * dz
        ldy = e1 * dx + e4 * dy + e7 * dz
        ldz = e2 * dx + e5 * dy + e8 * dz
        ax = e0 * bx + e3 * by + e6 * bz
        ay = e1 * bx + e4 * by + e7 * bz
        az = e2 * bx + e5 * by + e8 * bz
        wx = lwx
        wy = lwy
        wz = lwz
        dx = ldx
        dy = ldy
        dz = ldz
        if use_qd:
            v = qd[i]
            wz += v
            # (E^T w_parent) x (z qd)
            dx += lwy * v
            dy -= lwx * v
        if use_qdd:
            dz += qdd[i]
        # Newton-Euler of link i about its centre of mass
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        m = mass[i]
        tx = wy * cz - wz * cy
        ty = wz * cx - wx * cz
        tz = wx * cy - wy * cx
        fx = m * (ax + (dy * cz - dz * cy) + (wy * tz - wz * ty))
        fy = m * (ay + (dz * cx - dx * cz) + (wz * tx - wx * tz))
        fz = m * (az + (dx * cy - dy * cx) + (wx * ty - wy * tx))
        ixx = inertia[i, 0, 0]
        iyy = inertia[i, 1, 1]
        izz = inertia[i, 2, 2]
        ixy = inertia[i, 0, 1]
        iyz = inertia[i, 1, 2]
        ixz = inertia[i, 0, 2]
        hx = ixx * wx + ixy * wy + ixz * wz
        hy = ixy * wx + iyy * wy + iyz * wz
        hz = ixz * wx + iyz * wy + izz * wz
        w[i, _F] = fx
        w[i, _F + 1] = fy
        w[i, _F + 2] = fz
        # moment about the joint origin: I_c dw + w x I_c w + c x F
        w[i, _N] = (ixx * dx + ixy * dy + ixz * dz) + (wy * hz - wz * hy) + (cy * fz - cz * fy)
        w[i, _N + 1] = (ixy * dx + iyy * dy + iyz * dz) + (wz * hx - wx * hz) + (cz * fx - cx * fz)
        w[i, _N + 2] = (ixz * dx + iyz * dy + izz * dz) + (wx * hy - wy * hx) + (cx * fy - cy * fx)
    # backward: wrench transmitted through each joint, in its own frame
    fx = fy = fz = 0.0
    nx = ny = nz = 0.0
    for i in range(n - 1, -1, -1):
        fx += w[i, _F]
        fy += w[i, _F + 1]
        fz += w[i, _F + 2]
        nx += w[i, _N]
        ny += w[i, _N + 1]
        nz += w[i, _N + 2]
        out[i] = nz
        if i > 0:
            e0 = w[i, 0]
            e1 = w[i, 1]
            e2 = w[i, 2]
            e3 = w[i, 3]
            e4 = w[i, 4]
            e5 = w[i, 5]
            e6 = w[i, 6]
            e7 = w[i, 7]
            e8 = w[i, 8]
            px = pos[i, 0]
            py = pos[i, 1]
            pz = pos[i, 2]
            # to the parent's coordinates and about the parent's origin
            gfx = e0 * fx + e1 * fy + e2 * fz
            gfy = e3 * fx + e4 * fy + e5 * fz
            gfz = e6 * fx + e7 * fy + e8 * fz
            gnx = e0 * nx + e1 * ny + e2 * nz
            gny = e3 * nx + e4 * ny + e5 * nz
            gnz = e6 * nx + e7 * ny + e8 * nz
            fx = gfx
            fy = gfy
            fz = gfz
            nx = gnx + (py * gfz - pz * gfy)
            ny = gny + (pz * gfx - px * gfz)
            nz = gnz + (px * gfy - py * gfx)


@_ijit
def _crba(p, w):
    """Rigid-body mass matrix (no armature) into ``w[:, _W:_W + n]``.

    Needs the rotations in ``w``; fills the full symmetric matrix.
    """
    n = w.shape[0]
    mass = p.mass
    com = p.com
    inertia = p.inertia
    pos = p.pos
    # each link's inertia about its joint origin: m, h = m c, I_o = I_c + m (c.c 1 - c c^T)
    for i in range(n):
        m = mass[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        w[i, _CM] = m
        w[i, _CH] = m * cx
        w[i, _CH + 1] = m * cy
        w[i, _CH + 2] = m * cz
        w[i, _CI] = inertia[i, 0, 0] + m * (cy * cy + cz * cz)
        w[i, _CI + 1] = inertia[i, 1, 1] + m * (cx * cx + cz * cz)
        w[i, _CI + 2] = inertia[i, 2, 2] + m * (cx * cx + cy * cy)
        w[i, _CI + 3] = inertia[i, 0, 1] - m * cx * cy
        w[i, _CI + 4] = inertia[i, 1, 2] - m * cy * cz
        w[i, _CI + 5] = inertia[i, 0, 2] - m * cx * cz
    # composite inertias: add each subtree to its parent
    for i in range(n - 1, 0, -1):
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        m = w[i, _CM]
        hx = w[i, _CH]
        hy = w[i, _CH + 1]
        hz = w[i, _CH + 2]
        ixx = w[i, _CI]
        iyy = w[i, _CI + 1]
        izz = w[i, _CI + 2]
        ixy = w[i, _CI + 3]
        iyz = w[i, _CI + 4]
        ixz = w[i, _CI + 5]
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        # h' = E h
        gx = e0 * hx + e1 * hy + e2 * hz
        gy = e3 * hx + e4 * hy + e5 * hz
        gz = e6 * hx + e7 * hy + e8 * hz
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
        jxx = t0 * e0 + t1 * e1 + t2 * e2
        jyy = t3 * e3 + t4 * e4 + t5 * e5
        jzz = t6 * e6 + t7 * e7 + t8 * e8
        jxy = t0 * e3 + t1 * e4 + t2 * e5
        jyz = t3 * e6 + t4 * e7 + t5 * e8
        jxz = t0 * e6 + t1 * e7 + t2 * e8
        # parallel-axis shift from the child's origin p to the parent's origin
        s = m * (px * px + py * py + pz * pz) + 2.0 * (px * gx + py * gy + pz * gz)
        k = i - 1
        w[k, _CM] += m
        w[k, _CH] += m * px + gx
        w[k, _CH + 1] += m * py + gy
        w[k, _CH + 2] += m * pz + gz
        w[k, _CI] += jxx + s - m * px * px - 2.0 * px * gx
        w[k, _CI + 1] += jyy + s - m * py * py - 2.0 * py * gy
        w[k, _CI + 2] += jzz + s - m * pz * pz - 2.0 * pz * gz
        w[k, _CI + 3] += jxy - m * px * py - (px * gy + gx * py)
        w[k, _CI + 4] += jyz - m * py * pz - (py * gz + gy * pz)
        w[k, _CI + 5] += jxz - m * px * pz - (px * gz + gx * pz)
    # column i: the wrench that a unit acceleration of joint i needs from the composite
    # of links i..n-1, carried towards the base; its z moment at joint j is M[j, i].
    for i in range(n):
        nx = w[i, _CI + 5]
        ny = w[i, _CI + 4]
        nz = w[i, _CI + 2]
        fx = -w[i, _CH + 1]
        fy = w[i, _CH]
        fz = 0.0
        w[i, _W + i] = nz
        for j in range(i, 0, -1):
            e0 = w[j, 0]
            e1 = w[j, 1]
            e2 = w[j, 2]
            e3 = w[j, 3]
            e4 = w[j, 4]
            e5 = w[j, 5]
            e6 = w[j, 6]
            e7 = w[j, 7]
            e8 = w[j, 8]
            px = pos[j, 0]
            py = pos[j, 1]
            pz = pos[j, 2]
            gfx = e0 * fx + e1 * fy + e2 * fz
            gfy = e3 * fx + e4 * fy + e5 * fz
            gfz = e6 * fx + e7 * fy + e8 * fz
            gnx = e0 * nx + e1 * ny + e2 * nz
            gny = e3 * nx + e4 * ny + e5 * nz
            gnz = e6 * nx + e7 * ny + e8 * nz
            fx = gfx
            fy = gfy
            fz = gfz
            nx = gnx + (py * gfz - pz * gfy)
            ny = gny + (pz * gfx - px * gfz)
            nz = gnz + (px * gfy - py * gfx)
            w[j - 1, _W + i] = nz
            w[i, _W + j - 1] = nz


@_ijit
def _friction_at(p, i, v):
    """Friction torque on joint ``i`` at joint velocity ``v`` (rad/s), N m."""
    t = p.viscous[i] * v
    if v > 0.0:
        t += p.coulomb_pos[i]
    elif v < 0.0:
        t += p.coulomb_neg[i]
    return -t


@_ijit
def _friction(p, qd, out):
    """``out = friction_torque(qd)``, the torque friction exerts on the joints."""
    for i in range(qd.shape[0]):
        out[i] = _friction_at(p, i, qd[i])


@_ijit
def _cholesky_inplace(a):
    """Overwrite the lower triangle of SPD ``a`` with its Cholesky factor ``L``.

    The diagonal holds ``1 / L_jj``. Returns False (and leaves ``a`` partly
    overwritten) if ``a`` is not numerically positive definite.
    """
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        inv = 1.0 / math.sqrt(s)
        a[j, j] = inv
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t * inv
    return True


@_ijit
def _cholesky_subst(l, b, out):
    """Solve ``L L^T x = b`` with the factor of :func:`_cholesky_inplace`; ``out`` may be ``b``."""
    n = b.shape[0]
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
    if q.shape[0] > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _scratch(q.shape[0])
    _rotations(p, q, w)
    g = p.gravity
    _rnea(p, qd, qdd, True, True, g[0], g[1], g[2], w, out)
    armature = p.armature
    for i in range(q.shape[0]):
        out[i] += armature[i] * qdd[i] - _friction_at(p, i, qd[i])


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
    n = q.shape[0]
    if n > MAX_JOINTS:
        for i in range(n):
            _fill_nan(out[i])
        return
    w = _scratch(n)
    _rotations(p, q, w)
    _crba(p, w)
    for i in range(n):
        for j in range(n):
            out[i, j] = w[i, _W + j]
        out[i, i] += p.armature[i]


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
    if q.shape[0] > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _scratch(q.shape[0])
    _rotations(p, q, w)
    g = p.gravity
    _rnea(p, q, q, False, False, g[0], g[1], g[2], w, out)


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
    if q.shape[0] > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _scratch(q.shape[0])
    _rotations(p, q, w)
    _rnea(p, qd, qd, True, False, 0.0, 0.0, 0.0, w, out)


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
    n = q.shape[0]
    if n > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _scratch(n)
    _rotations(p, q, w)
    mass = p.mass
    com = p.com
    inertia = p.inertia
    pos = p.pos
    # forward: angular velocity and origin velocity of each link (own coordinates),
    # stored in the composite-inertia columns, and the link momentum about its origin
    wx = wy = wz = 0.0
    vx = vy = vz = 0.0
    for i in range(n):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        bx = vx + (wy * pz - wz * py)
        by = vy + (wz * px - wx * pz)
        bz = vz + (wx * py - wy * px)
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        lwx = e0 * wx + e3 * wy + e6 * wz
        lwy = e1 * wx + e4 * wy + e7 * wz
        lwz = e2 * wx + e5 * wy + e8 * wz
        vx = e0 * bx + e3 * by + e6 * bz
        vy = e1 * bx + e4 * by + e7 * bz
        vz = e2 * bx + e5 * by + e8 * bz
        wx = lwx
        wy = lwy
        wz = lwz + qd[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        m = mass[i]
        fx = m * (vx + (wy * cz - wz * cy))
        fy = m * (vy + (wz * cx - wx * cz))
        fz = m * (vz + (wx * cy - wy * cx))
        w[i, _CM] = wx
        w[i, _CM + 1] = wy
        w[i, _CM + 2] = wz
        w[i, _CM + 3] = vx
        w[i, _CM + 4] = vy
        w[i, _CM + 5] = vz
        w[i, _F] = fx
        w[i, _F + 1] = fy
        w[i, _F + 2] = fz
        ixx = inertia[i, 0, 0]
        iyy = inertia[i, 1, 1]
        izz = inertia[i, 2, 2]
        ixy = inertia[i, 0, 1]
        iyz = inertia[i, 1, 2]
        ixz = inertia[i, 0, 2]
        w[i, _N] = (ixx * wx + ixy * wy + ixz * wz) + (cy * fz - cz * fy)
        w[i, _N + 1] = (ixy * wx + iyy * wy + iyz * wz) + (cz * fx - cx * fz)
        w[i, _N + 2] = (ixz * wx + iyz * wy + izz * wz) + (cx * fy - cy * fx)
    # backward: subtree momentum H_k about joint k's origin, k's coordinates
    fx = fy = fz = 0.0
    nx = ny = nz = 0.0
    for i in range(n - 1, -1, -1):
        fx += w[i, _F]
        fy += w[i, _F + 1]
        fz += w[i, _F + 2]
        nx += w[i, _N]
        ny += w[i, _N + 1]
        nz += w[i, _N + 2]
        wx = w[i, _CM]
        wy = w[i, _CM + 1]
        vx = w[i, _CM + 3]
        vy = w[i, _CM + 4]
        # -z . (v x* H): angular part of v x* H is w x H_n + v x H_f
        out[i] = -((wx * ny - wy * nx) + (vx * fy - vy * fx))
        if i > 0:
            e0 = w[i, 0]
            e1 = w[i, 1]
            e2 = w[i, 2]
            e3 = w[i, 3]
            e4 = w[i, 4]
            e5 = w[i, 5]
            e6 = w[i, 6]
            e7 = w[i, 7]
            e8 = w[i, 8]
            px = pos[i, 0]
            py = pos[i, 1]
            pz = pos[i, 2]
            gfx = e0 * fx + e1 * fy + e2 * fz
            gfy = e3 * fx + e4 * fy + e5 * fz
            gfz = e6 * fx + e7 * fy + e8 * fz
            gnx = e0 * nx + e1 * ny + e2 * nz
            gny = e3 * nx + e4 * ny + e5 * nz
            gnz = e6 * nx + e7 * ny + e8 * nz
            fx = gfx
            fy = gfy
            fz = gfz
            nx = gnx + (py * gfz - pz * gfy)
            ny = gny + (pz * gfx - px * gfz)
            nz = gnz + (px * gfy - py * gfx)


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
    _friction(p, qd, out)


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
    n = q.shape[0]
    if n > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _scratch(n)
    _rotations(p, q, w)
    g = p.gravity
    _rnea(p, qd, qd, True, False, g[0], g[1], g[2], w, out)
    _crba(p, w)
    armature = p.armature
    for i in range(n):
        # tau + friction_torque(qd) - (C qd + g)
        out[i] = tau[i] + _friction_at(p, i, qd[i]) - out[i]
        w[i, _W + i] += armature[i]
    m = w[:, _W:]
    if _cholesky_inplace(m):
        _cholesky_subst(m, out, out)
    else:
        _fill_nan(out)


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
        _fill_nan(out)
        return
    l = _stack_array(n, n)
    for i in range(n):
        for j in range(i + 1):
            l[i, j] = m[i, j]
    if _cholesky_inplace(l):
        _cholesky_subst(l, b, out)
    else:
        _fill_nan(out)


# --------------------------------------------------------------------------------- #
# articulated-body algorithm: kept as the measured alternative to CRBA + Cholesky
# (slower for six joints, see bench/bench_dynamics.py) and as a cross-check.


@_ijit
def _rot_congruence(w, i, src, dst, t):
    """``w[i, dst] = E w[i, src] E^T`` for 3x3 blocks, ``t`` a 9-vector temporary."""
    for r in range(3):
        for c in range(3):
            t[3 * r + c] = (w[i, 3 * r] * w[i, src + c] + w[i, 3 * r + 1] * w[i, src + 3 + c]
                            + w[i, 3 * r + 2] * w[i, src + 6 + c])
    for r in range(3):
        for c in range(3):
            w[i, dst + 3 * r + c] = (t[3 * r] * w[i, 3 * c] + t[3 * r + 1] * w[i, 3 * c + 1]
                                     + t[3 * r + 2] * w[i, 3 * c + 2])


@_kjit
def _forward_dynamics_aba(p, q, qd, tau, out):
    """:func:`forward_dynamics` by Featherstone's articulated-body algorithm."""
    n = q.shape[0]
    if n > MAX_JOINTS:
        _fill_nan(out)
        return
    w = _stack_array(n + 1, _AW)
    t = w[n]
    _rotations(p, q, w)
    mass = p.mass
    com = p.com
    inertia = p.inertia
    pos = p.pos
    # pass 1: velocities, velocity-product accelerations, rigid inertias, bias forces
    wx = wy = wz = 0.0
    vx = vy = vz = 0.0
    for i in range(n):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        bx = vx + (wy * pz - wz * py)
        by = vy + (wz * px - wx * pz)
        bz = vz + (wx * py - wy * px)
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        lwx = e0 * wx + e3 * wy + e6 * wz
        lwy = e1 * wx + e4 * wy + e7 * wz
        lwz = e2 * wx + e5 * wy + e8 * wz
        vx = e0 * bx + e3 * by + e6 * bz
        vy = e1 * bx + e4 * by + e7 * bz
        vz = e2 * bx + e5 * by + e8 * bz
        v = qd[i]
        wx = lwx
        wy = lwy
        wz = lwz + v
        # c = v_i x (S qd_i)
        w[i, _AC] = wy * v
        w[i, _AC + 1] = -wx * v
        w[i, _AC + 2] = 0.0
        w[i, _AC + 3] = vy * v
        w[i, _AC + 4] = -vx * v
        w[i, _AC + 5] = 0.0
        m = mass[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        hx = m * cx
        hy = m * cy
        hz = m * cz
        ixx = inertia[i, 0, 0] + m * (cy * cy + cz * cz)
        iyy = inertia[i, 1, 1] + m * (cx * cx + cz * cz)
        izz = inertia[i, 2, 2] + m * (cx * cx + cy * cy)
        ixy = inertia[i, 0, 1] - m * cx * cy
        iyz = inertia[i, 1, 2] - m * cy * cz
        ixz = inertia[i, 0, 2] - m * cx * cz
        w[i, _AA] = ixx
        w[i, _AA + 1] = ixy
        w[i, _AA + 2] = ixz
        w[i, _AA + 3] = ixy
        w[i, _AA + 4] = iyy
        w[i, _AA + 5] = iyz
        w[i, _AA + 6] = ixz
        w[i, _AA + 7] = iyz
        w[i, _AA + 8] = izz
        # B = skew(h), D = m 1
        w[i, _AB] = 0.0
        w[i, _AB + 1] = -hz
        w[i, _AB + 2] = hy
        w[i, _AB + 3] = hz
        w[i, _AB + 4] = 0.0
        w[i, _AB + 5] = -hx
        w[i, _AB + 6] = -hy
        w[i, _AB + 7] = hx
        w[i, _AB + 8] = 0.0
        for k in range(9):
            w[i, _AD + k] = 0.0
        w[i, _AD] = m
        w[i, _AD + 4] = m
        w[i, _AD + 8] = m
        # momentum (n_h, f_h) = I v, then pA = v x* (I v)
        nhx = (ixx * wx + ixy * wy + ixz * wz) + (hy * vz - hz * vy)
        nhy = (ixy * wx + iyy * wy + iyz * wz) + (hz * vx - hx * vz)
        nhz = (ixz * wx + iyz * wy + izz * wz) + (hx * vy - hy * vx)
        fhx = m * vx + (wy * hz - wz * hy)
        fhy = m * vy + (wz * hx - wx * hz)
        fhz = m * vz + (wx * hy - wy * hx)
        w[i, _AP] = (wy * nhz - wz * nhy) + (vy * fhz - vz * fhy)
        w[i, _AP + 1] = (wz * nhx - wx * nhz) + (vz * fhx - vx * fhz)
        w[i, _AP + 2] = (wx * nhy - wy * nhx) + (vx * fhy - vy * fhx)
        w[i, _AP + 3] = wy * fhz - wz * fhy
        w[i, _AP + 4] = wz * fhx - wx * fhz
        w[i, _AP + 5] = wx * fhy - wy * fhx
    # pass 2: articulated inertias and bias forces, tip to base
    for i in range(n - 1, -1, -1):
        for k in range(3):
            w[i, _AU + k] = w[i, _AA + 3 * k + 2]
            w[i, _AU + 3 + k] = w[i, _AB + 6 + k]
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
        _rot_congruence(w, i, _AA, _AA, t)
        _rot_congruence(w, i, _AB, _AB, t)
        _rot_congruence(w, i, _AD, _AD, t)
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        k = i - 1
        # K = B p^ (row r = B[r] x p), G = D p^ (row r = D[r] x p)
        for r in range(3):
            b0 = w[i, _AB + 3 * r]
            b1 = w[i, _AB + 3 * r + 1]
            b2 = w[i, _AB + 3 * r + 2]
            t[3 * r] = b1 * pz - b2 * py
            t[3 * r + 1] = b2 * px - b0 * pz
            t[3 * r + 2] = b0 * py - b1 * px
        for r in range(3):
            for c in range(3):
                w[k, _AA + 3 * r + c] += w[i, _AA + 3 * r + c] - t[3 * r + c] - t[3 * c + r]
        for r in range(3):
            d0 = w[i, _AD + 3 * r]
            d1 = w[i, _AD + 3 * r + 1]
            d2 = w[i, _AD + 3 * r + 2]
            t[3 * r] = d1 * pz - d2 * py
            t[3 * r + 1] = d2 * px - d0 * pz
            t[3 * r + 2] = d0 * py - d1 * px
        # A -= p^ G (column c = p x G[:, c]); B += p^ D (column c = p x D[:, c])
        for c in range(3):
            g0 = t[c]
            g1 = t[3 + c]
            g2 = t[6 + c]
            w[k, _AA + c] -= py * g2 - pz * g1
            w[k, _AA + 3 + c] -= pz * g0 - px * g2
            w[k, _AA + 6 + c] -= px * g1 - py * g0
            d0 = w[i, _AD + c]
            d1 = w[i, _AD + 3 + c]
            d2 = w[i, _AD + 6 + c]
            w[k, _AB + c] += w[i, _AB + c] + (py * d2 - pz * d1)
            w[k, _AB + 3 + c] += w[i, _AB + 3 + c] + (pz * d0 - px * d2)
            w[k, _AB + 6 + c] += w[i, _AB + 6 + c] + (px * d1 - py * d0)
            for r in range(3):
                w[k, _AD + 3 * r + c] += w[i, _AD + 3 * r + c]
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        nx = w[i, _AP]
        ny = w[i, _AP + 1]
        nz = w[i, _AP + 2]
        fx = w[i, _AP + 3]
        fy = w[i, _AP + 4]
        fz = w[i, _AP + 5]
        gfx = e0 * fx + e1 * fy + e2 * fz
        gfy = e3 * fx + e4 * fy + e5 * fz
        gfz = e6 * fx + e7 * fy + e8 * fz
        w[k, _AP] += e0 * nx + e1 * ny + e2 * nz + (py * gfz - pz * gfy)
        w[k, _AP + 1] += e3 * nx + e4 * ny + e5 * nz + (pz * gfx - px * gfz)
        w[k, _AP + 2] += e6 * nx + e7 * ny + e8 * nz + (px * gfy - py * gfx)
        w[k, _AP + 3] += gfx
        w[k, _AP + 4] += gfy
        w[k, _AP + 5] += gfz
    # pass 3: accelerations, base to tip; gravity as an upward base acceleration
    g = p.gravity
    dx = dy = dz = 0.0
    ax = -g[0]
    ay = -g[1]
    az = -g[2]
    for i in range(n):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        e0 = w[i, 0]
        e1 = w[i, 1]
        e2 = w[i, 2]
        e3 = w[i, 3]
        e4 = w[i, 4]
        e5 = w[i, 5]
        e6 = w[i, 6]
        e7 = w[i, 7]
        e8 = w[i, 8]
        # spatial (not classical) acceleration: a_i = X a_parent + c_i
        bx = ax + (dy * pz - dz * py)
        by = ay + (dz * px - dx * pz)
        bz = az + (dx * py - dy * px)
        ldx = e0 * dx + e3 * dy + e6 * dz + w[i, _AC]
        ldy = e1 * dx + e4 * dy + e7 * dz + w[i, _AC + 1]
        ldz = e2 * dx + e5 * dy + e8 * dz + w[i, _AC + 2]
        ax = e0 * bx + e3 * by + e6 * bz + w[i, _AC + 3]
        ay = e1 * bx + e4 * by + e7 * bz + w[i, _AC + 4]
        az = e2 * bx + e5 * by + e8 * bz + w[i, _AC + 5]
        dx = ldx
        dy = ldy
        dz = ldz
        ua = w[i, _AU] * dx + w[i, _AU + 1] * dy + w[i, _AU + 2] * dz
        ul = w[i, _AU + 3] * ax + w[i, _AU + 4] * ay + w[i, _AU + 5] * az
        qddi = (w[i, _Au] - (ua + ul)) / w[i, _Ad]
        out[i] = qddi
        dz += qddi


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
