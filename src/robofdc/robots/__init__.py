"""Robot models: :class:`RobotModel` (a Pinocchio ``Model`` plus friction, motor
inertia and joint limits), the robots shipped with robofdc and any URDF file
(:func:`load`).
"""

from __future__ import annotations

from robofdc.robots.dh import from_standard_dh
from robofdc.robots.model import RobotModel
from robofdc.robots.puma560 import puma560
from robofdc.robots.urdf import NAMES, from_urdf, load, urdf_path

__all__ = ["NAMES", "RobotModel", "from_standard_dh", "from_urdf", "load", "puma560",
           "urdf_path"]
