"""Controllers: the computed-torque baseline and the paper's fault-tolerant family
(Sec. 3.3, Eq. 41-58): VSC, BVSC, FBVSC, MFBVSC, AMFBVSC."""

from robofdc.control.amfbvsc import AMFBVSC
from robofdc.control.bvsc import BVSC, BVSCState, RealTimeLoop
from robofdc.control.ctc import ComputedTorquePID, baseline_controller
from robofdc.control.fbvsc import FBVSC
from robofdc.control.gains import (AdaptiveGains, BacksteppingGains, ControlSettings,
                                   FuzzyPIDGains, ObserverFeedbackGains, VSCGains)
from robofdc.control.mfbvsc import MFBVSC
from robofdc.control.registry import CONTROLLERS, make_controller, parse_controllers
from robofdc.control.vsc import VSC, VSCState

__all__ = ["AMFBVSC", "AdaptiveGains", "BVSC", "BVSCState", "BacksteppingGains", "CONTROLLERS",
           "ComputedTorquePID", "ControlSettings", "FBVSC", "FuzzyPIDGains", "MFBVSC",
           "ObserverFeedbackGains", "RealTimeLoop", "VSC", "VSCGains", "VSCState",
           "baseline_controller", "make_controller", "parse_controllers"]
