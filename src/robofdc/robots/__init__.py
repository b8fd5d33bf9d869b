"""Robot models: :class:`RobotModel` (a Pinocchio ``Model`` plus friction, motor
inertia and joint limits) and the models shipped with robofdc.
"""

from __future__ import annotations

from robofdc.robots.dh import from_standard_dh
from robofdc.robots.model import RobotModel
from robofdc.robots.puma560 import puma560

__all__ = ["RobotModel", "from_standard_dh", "puma560"]
