"""Closed-loop simulation: plant integration, measurement, plug-in interfaces, loops."""

from robofdc.sim.interfaces import (CompiledController, CompiledObserver, Controller, Observer,
                                    ObserverOutput)
from robofdc.sim.loop import SimResult, run_observer, simulate, simulate_scenario

__all__ = ["CompiledController", "CompiledObserver", "Controller", "Observer", "ObserverOutput", "SimResult", "run_observer", "simulate",
           "simulate_scenario"]
