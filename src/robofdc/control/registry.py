"""Controller names -> classes, and construction from the ``[control]`` settings."""

from __future__ import annotations

from robofdc.control.amfbvsc import AMFBVSC
from robofdc.control.bvsc import BVSC
from robofdc.control.fbvsc import FBVSC
from robofdc.control.gains import ControlSettings
from robofdc.control.mfbvsc import MFBVSC
from robofdc.control.vsc import VSC
from robofdc.errors import bad
from robofdc.robots import RobotModel

#: The paper's fault-tolerant controllers, in the order of Sec. 3.3.
CONTROLLERS: dict[str, type] = {"VSC": VSC, "BVSC": BVSC, "FBVSC": FBVSC,
                                "MFBVSC": MFBVSC, "AMFBVSC": AMFBVSC}
#: Controllers that need the feedback observer's output in ``step``.
NEEDS_OBSERVER: frozenset[str] = frozenset({"MFBVSC", "AMFBVSC"})


def parse_controllers(names: str | list[str] | tuple[str, ...], what: str = "--controllers"
                      ) -> tuple[str, ...]:
    """Validate a comma list (or sequence) of controller names, keeping its order."""
    items = names.split(",") if isinstance(names, str) else list(names)
    items = [s.strip() for s in items]
    if not items or any(s not in CONTROLLERS for s in items) or len(set(items)) != len(items):
        raise bad(what, f"distinct names among {','.join(CONTROLLERS)}",
                  names if isinstance(names, str) else ",".join(map(str, names)))
    return tuple(items)


def make_controller(name: str, nominal: RobotModel, settings: ControlSettings | None = None,
                    network=None):
    """Build controller ``name`` on the nominal model with the ``[control]`` gains.

    ``network`` is the feedback ANHVSO's torque network (VSC, MFBVSC, AMFBVSC add its
    output to the compensated fault estimate); the others ignore it.
    """
    s = settings or ControlSettings()
    if name not in CONTROLLERS:
        raise bad("controller", f"one of {list(CONTROLLERS)}", name)
    if name == "VSC":
        return VSC(nominal, s.vsc(), s.vsc_compensate_fault, s.fault_cutoff_hz, network=network)
    kw = {"gains": s.backstepping()}
    if name in ("FBVSC", "MFBVSC", "AMFBVSC"):
        kw["fuzzy"] = s.fuzzy()
    if name in ("MFBVSC", "AMFBVSC"):
        kw["observer"] = s.observer()
        kw["network"] = network
    if name == "AMFBVSC":
        kw["adaptive"] = s.adaptive()
    return CONTROLLERS[name](nominal, **kw)
