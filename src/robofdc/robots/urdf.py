"""Robots from URDF files, and the named robots: :func:`load`.

``load("puma560")`` is :func:`robofdc.robots.puma560`; ``"ur5"``, ``"ur10"`` and
``"panda"`` are the URDF files of the ``example-robot-data`` package (installed with
robofdc, read from disk, never downloaded); anything else is read as a URDF file
through Pinocchio's parser (``pinocchio.buildModelFromUrdf``), fixed base.

What a URDF gives the :class:`~robofdc.robots.RobotModel`:

- **Joint limits**: position (``lower``, ``upper``), speed (``velocity``) and torque
  (``effort``) from each joint's ``<limit>`` element; a speed or torque limit that
  is zero or missing, which URDF files write when they state none, becomes ``inf``.
- **Friction**: viscous friction from ``<dynamics damping>`` (N m s/rad) and a
  symmetric Coulomb friction from ``<dynamics friction>`` (N m), the two terms
  Pinocchio reads (``Model.damping``, ``Model.friction``). Where the file states
  none, friction is **zero** (and ``RobotModel.friction`` is False where every term
  is zero). Friction is a property of each robot's drives, not of its geometry,
  and it is what the observers must tell faults from: a value invented here (a
  fraction of the torque limit, say) would put an unmeasured disturbance into every
  plant. Where measured values exist, build a :class:`~robofdc.robots.RobotModel`
  from ``robot.pin_model`` with them.
- **Motor inertia**: ``Model.armature`` as the parser leaves it. URDF has no element
  for it, so it is **zero** (``motor_inertia=False``) unless the model carries one.
- **Gravity**: Pinocchio's default, ``(0, 0, -9.81)`` m/s^2 along the base z axis.

Every joint must be revolute with position limits, in one serial chain from the
base (1 to :data:`robofdc.dynamics.MAX_JOINTS` joints); fixed joints are merged into
their links by the parser, and ``lock`` names joints to hold at their neutral
position (``pinocchio.buildReducedModel``; the Panda's two finger joints, closed).
Anything else is refused with a one-line :class:`~robofdc.errors.ConfigError` that
names the file and the joint.
"""

from __future__ import annotations

import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from robofdc.dynamics import MAX_JOINTS
from robofdc.errors import ConfigError, bad, one_line
from robofdc.robots.model import RobotModel
from robofdc.robots.puma560 import puma560

__all__ = ["NAMES", "from_urdf", "load", "urdf_path"]

#: Each named robot of example-robot-data: its loader class there (which names the
#: URDF file), the joints locked and the robot's name.
_DATA = {
    "ur5": ("UR5Loader", (), "UR5"),
    "ur10": ("UR10Loader", (), "UR10"),
    "panda": ("PandaLoader", ("panda_finger_joint1", "panda_finger_joint2"), "Franka Panda"),
}
#: Robots :func:`load` knows by name.
NAMES = ("puma560",) + tuple(_DATA)

# What each Pinocchio joint model that is not a bounded revolute joint is, in URDF terms.
_KINDS = {
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelFreeFlyer": "floating (a free-flying base)",
    "JointModelPlanar": "planar",
    "JointModelSpherical": "spherical", "JointModelSphericalZYX": "spherical",
    "JointModelTranslation": "a translation joint",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous",
    "JointModelRUBZ": "continuous", "JointModelRevoluteUnboundedUnaligned": "continuous",
}
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def load(name_or_path: str | os.PathLike) -> RobotModel:
    """A robot by name (:data:`NAMES`) or from a URDF file.

    Parameters
    ----------
    name_or_path : str or path-like
        ``"puma560"`` (:func:`robofdc.robots.puma560`, motor inertia and friction
        included), ``"ur5"``, ``"ur10"``, ``"panda"`` (its seven arm joints, fingers
        locked closed), or the path of a URDF file (:func:`from_urdf`).

    Returns
    -------
    RobotModel

    Raises
    ------
    robofdc.errors.ConfigError
        For an unknown name or a missing file, a file that is not a URDF, or a robot
        that is not a serial chain of revolute joints with limits.

    Examples
    --------
    >>> load("panda").n_joints
    7
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise bad("robot", f"one of {', '.join(NAMES)} or a URDF file",
                  type(name_or_path).__name__)
    if isinstance(name_or_path, str) and name_or_path.lower() in NAMES:
        name = name_or_path.lower()
        if name == "puma560":
            return puma560()
        _, lock, title = _DATA[name]
        return from_urdf(urdf_path(name), name=title, lock=lock)
    path = Path(name_or_path)
    if not path.is_file():
        raise ConfigError(f"robot: expected one of {', '.join(NAMES)} or a URDF file, "
                          f"got {os.fspath(path)!r} (no such file)")
    return from_urdf(path)


def urdf_path(name: str) -> Path:
    """The installed URDF file of a named robot of ``example-robot-data``.

    Parameters
    ----------
    name : str
        ``"ur5"``, ``"ur10"`` or ``"panda"``.

    Returns
    -------
    pathlib.Path
        Found through the package's own loader classes and search path
        (``example_robot_data.utils.getModelPath``), without building the robot.
    """
    if name not in _DATA:
        raise bad("robot", f"one of {', '.join(_DATA)}", name)
    try:
        from example_robot_data import robots_loader
        from example_robot_data.utils import getModelPath
    except ImportError:
        raise ConfigError(f"robot {name!r}: needs the package example-robot-data-loaders "
                          "(a dependency of robofdc); it is not installed") from None
    loader = getattr(robots_loader, _DATA[name][0])
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        return Path(getModelPath(sub)) / sub
    except OSError:
        raise ConfigError(f"robot {name!r}: the file {sub} of the package "
                          "example-robot-data is not installed") from None


def from_urdf(path: str | os.PathLike, name: str | None = None,
              lock: Sequence[str] = ()) -> RobotModel:
    """A robot from a URDF file, with the rules of the module notes.

    Parameters
    ----------
    path : str or path-like
        The URDF file (meshes are not read).
    name : str, optional
        The robot's name; default the file's ``<robot name>``.
    lock : sequence of str
        Joints to hold at their neutral position (e.g. a gripper's fingers).

    Returns
    -------
    RobotModel
    """
    path = Path(path)
    where = f"robot {os.fspath(path)!r}"
    try:
        ET.parse(path)
    except FileNotFoundError:
        raise ConfigError(f"{where}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror})") from None
    except ET.ParseError as exc:
        raise ConfigError(f"{where}: not well-formed XML ({exc})") from None
    model, messages = _parse(path)
    if model is None:
        reason = _first_error(messages)
        raise ConfigError(f"{where}: not a valid URDF" + (f" ({reason})" if reason else ""))
    if messages:  # the parser's warnings about a model it built, as it wrote them
        sys.stderr.write(messages)
    model = _locked(model, lock, where)
    _check_chain(model, where)
    n = int(model.nv)
    viscous = np.asarray(model.damping, dtype=float).copy()
    coulomb_abs = np.asarray(model.friction, dtype=float).copy()
    for label, values in (("damping", viscous), ("friction", coulomb_abs)):
        bad_joint = np.flatnonzero(~(np.isfinite(values) & (values >= 0.0)))
        if bad_joint.size:
            j = int(bad_joint[0])
            raise ConfigError(f"{where}: joint {model.names[j + 1]!r} has <dynamics "
                              f"{label}={values[j]!r}>; expected a finite value >= 0")
    armature = np.asarray(model.armature, dtype=float)
    return RobotModel(
        name=name or model.name or path.stem,
        pin_model=model,
        viscous_friction=viscous,
        coulomb_friction=np.stack([coulomb_abs, -coulomb_abs], axis=-1).reshape(n, 2),
        q_min=np.asarray(model.lowerPositionLimit, dtype=float),
        q_max=np.asarray(model.upperPositionLimit, dtype=float),
        motor_inertia=bool(armature.any()),
        friction=bool(viscous.any() or coulomb_abs.any()),
        qd_max=_stated(model.velocityLimit),
        tau_max=_stated(model.effortLimit),
    )


def _stated(limit: np.ndarray) -> np.ndarray:
    """A URDF speed or torque limit, ``inf`` where the file states none (zero)."""
    limit = np.asarray(limit, dtype=float)
    return np.where(limit > 0.0, limit, np.inf)


def _locked(model: pin.Model, lock: Sequence[str], where: str) -> pin.Model:
    if isinstance(lock, str):
        lock = (lock,)
    ids = []
    for joint in lock:
        if not model.existJointName(joint):
            raise ConfigError(f"{where}: no joint {joint!r} to lock")
        ids.append(model.getJointId(joint))
    if not ids:
        return model
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def _check_chain(model: pin.Model, where: str) -> None:
    """Refuse, naming the joint, what the kernels cannot take."""
    if model.njoints < 2:
        raise ConfigError(f"{where}: no movable joint; expected 1 to {MAX_JOINTS} "
                          "revolute joints")
    for j in range(1, model.njoints):
        name = model.names[j]
        kind = model.joints[j].shortname()
        if kind not in _REVOLUTE:
            what = _KINDS.get(kind, kind)
            expected = ("revolute joints with position limits" if what == "continuous"
                        else "revolute joints only")
            raise ConfigError(f"{where}: joint {name!r} is {what}; expected {expected}")
        if model.parents[j] != j - 1:
            raise ConfigError(f"{where}: joint {name!r} branches off joint "
                              f"{model.names[model.parents[j]]!r}; expected one serial chain")
    if model.njoints - 1 > MAX_JOINTS:
        raise ConfigError(f"{where}: {model.njoints - 1} joints; expected at most {MAX_JOINTS}")
    lo = np.asarray(model.lowerPositionLimit, dtype=float)
    hi = np.asarray(model.upperPositionLimit, dtype=float)
    for j in np.flatnonzero(~(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))):
        raise ConfigError(f"{where}: joint {model.names[int(j) + 1]!r} has position limits "
                          f"[{lo[j]!r}, {hi[j]!r}]; expected finite lower < upper")


def _parse(path: Path) -> tuple[pin.Model | None, str]:
    """Pinocchio's model of a URDF file (None if it fails) and what its parser wrote
    to file descriptor 2: urdfdom prints its errors there, over several lines, and
    the caller reports them in one (or, for a model that was built, passes them on).
    Whatever another thread writes there meanwhile is collected with them."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError):
            model = None
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        return model, tmp.read().decode(errors="replace")


def _first_error(text: str) -> str:
    """urdfdom's first ``Error:`` message, one line."""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return one_line(line[len("Error:"):].strip())
    return ""
