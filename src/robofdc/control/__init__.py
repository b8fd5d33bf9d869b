"""Controllers: the computed-torque baseline and the paper's fault-tolerant family."""

from robofdc.control.ctc import ComputedTorquePID

__all__ = ["ComputedTorquePID"]
