"""What a control campaign (``[campaign] kind = "control"``) adds to a design.

A control campaign runs the fault-tolerant controllers at every design point
(:mod:`robofdc.campaign.control_tasks`) instead of the observers. Its file is a
campaign file whose ``[campaign]`` sets ``kind = "control"``, with the sections the
controllers need (``[control]``: their gains; ``[observers]``: the ANHVSO's in the
loop) and ``[control_campaign]`` (:class:`ControlCampaignSettings`). ``[diagnosis]``
is not a section of it, nor the observer campaign's keys of ``[campaign]``
(:data:`OBSERVER_ONLY`); ``[sweep] fault_kind`` is refused too, since every point runs
every fault kind of ``[control_campaign] faults``, and ``[sweep] robot`` is allowed
(each robot gets its own defaults, ``docs/robots.md``).

The noise-sized settings of the controllers follow ``[sweep] noise_scale`` unless
``follow_noise = false`` (:func:`point_control_settings`): the sensor-jump threshold
and the AMFBVSC's boundary layer are sized in standard deviations of the position
noise (``docs/method-control.md``), so they scale with it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robofdc.config import build_sections, scenario_from_sections, with_robot_defaults
from robofdc.control.experiment import FAULTS, parse_faults
from robofdc.control.gains import ControlSettings
from robofdc.control.registry import parse_controllers
from robofdc.errors import bad
from robofdc.params import check_bool, check_choice, check_real, param, set_field
from robofdc.scenario import ROBOT_NAMES, check_joint_count

#: Campaign kinds (``[campaign] kind``).
KINDS: tuple[str, ...] = ("observers", "control")
#: The order a control campaign tests, best first: AMFBVSC < MFBVSC < FBVSC < BVSC in
#: the maximum deviation from the fault-free run.
CHAIN: tuple[str, ...] = ("AMFBVSC", "MFBVSC", "FBVSC", "BVSC")
#: ``[campaign]`` keys of an observer campaign only (detector, classifier, network).
OBSERVER_ONLY: tuple[str, ...] = ("detector_quantile", "calibration_runs", "settle_s",
                                  "classifier", "classifier_samples", "nn",
                                  "nn_train_runs", "nn_max_iter", "nn_hidden")
#: The shortest stretch after the onset a control run must keep, s (as ``robofdc control``).
ONSET_MARGIN_S = 0.1


@dataclass(frozen=True)
class ControlCampaignSettings:
    """``[control_campaign]``: what each point of a control campaign runs and measures."""

    controllers: tuple[str, ...] = param(("VSC", "BVSC", "FBVSC", "MFBVSC", "AMFBVSC"), "-",
                                         "controllers run at every point: BVSC, FBVSC, "
                                         "MFBVSC and AMFBVSC, and VSC if listed")
    faults: tuple[str, ...] = param(FAULTS, "-", "fault kinds run at every point (each "
                                    "against the fault-free run of the same controller)")
    transient_s: float = param(0.5, "s", "start-up transient left out of every metric")
    chatter_cutoff_hz: float = param(50.0, "Hz", "chattering index: share of the torque "
                                     "variance above this frequency")
    follow_noise: bool = param(True, "-", "scale [control] jump_threshold_rad and "
                               "adapt_boundary_rad_s with [sweep] noise_scale")

    def __post_init__(self) -> None:
        names = parse_controllers(_listed(self.controllers), "controllers")
        if not set(CHAIN) <= set(names):
            raise bad("controllers", f"a list holding {', '.join(CHAIN[::-1])} (the order the "
                      "campaign measures; VSC optional)", list(names))
        set_field(self, "controllers", tuple(c for c in ("VSC",) + CHAIN[::-1] if c in names))
        set_field(self, "faults", parse_faults(_listed(self.faults), "faults"))
        set_field(self, "transient_s", check_real("transient_s", self.transient_s, low=0.0,
                                                  high=1e4))
        set_field(self, "chatter_cutoff_hz", check_real(
            "chatter_cutoff_hz", self.chatter_cutoff_hz, low=0.0, low_open=True, high=1e6))
        set_field(self, "follow_noise", check_bool("follow_noise", self.follow_noise))


def _listed(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) else value


def control_schema() -> dict[str, type]:
    """Sections a control campaign adds to the scenario's and ``[campaign]``."""
    from robofdc.observers import ObserverGains
    return {"observers": ObserverGains, "control": ControlSettings,
            "control_campaign": ControlCampaignSettings}


def check_control_doc(doc: Mapping[str, Any], sweep: Mapping[str, Any]) -> None:
    """Refuse the keys of an observer campaign in a control campaign's document."""
    table = doc.get("campaign", {})
    for key in OBSERVER_ONLY:
        if isinstance(table, Mapping) and key in table:
            raise bad(f"campaign.{key}", "no detector, classifier or network key in a "
                      "control campaign (kind = \"control\")", table[key])
    if "fault_kind" in sweep:
        raise bad("sweep.fault_kind", "no fault_kind in a control campaign (every point runs "
                  "[control_campaign] faults)", sweep["fault_kind"])


def check_control_time_base(sections_by_robot: Mapping[str, Mapping[str, Any]],
                            onsets: set[float], swept_onset: bool) -> None:
    """Refuse onsets outside ``[transient_s, duration_s - 0.1 s)`` of any robot's base
    (``robofdc control``'s condition: a fault-free stretch before, a faulty one after)."""
    where = "sweep.onset_s" if swept_onset else "fault.onset_s"
    for sections in sections_by_robot.values():
        lo = sections["control_campaign"].transient_s
        sim = sections["simulation"]
        hi = sim.duration_s - ONSET_MARGIN_S
        if not lo < hi:
            raise bad("control_campaign.transient_s", f"a time < duration_s - "
                      f"{ONSET_MARGIN_S:g} s = {hi:g} s", lo)
        for onset in sorted(onsets):
            if not lo <= onset < hi:
                raise bad(where, f"onsets in [transient_s, duration_s - {ONSET_MARGIN_S:g} s)"
                          f" = [{lo:g}, {hi:g}) s", onset)


def point_control_settings(sections: Mapping[str, Any], values: Mapping[str, Any]
                           ) -> ControlSettings:
    """The ``[control]`` gains of a point: the base's, its noise-sized settings times the
    point's ``noise_scale`` when ``[control_campaign] follow_noise``."""
    ctl = sections["control"]
    k = float(values.get("noise_scale", 1.0))
    if k == 1.0 or not sections["control_campaign"].follow_noise:
        return ctl
    return dataclasses.replace(ctl, jump_threshold_rad=ctl.jump_threshold_rad * k,
                               adapt_boundary_rad_s=ctl.adapt_boundary_rad_s * k)


def robot_sections(doc: dict, robots: Any, schema: Mapping[str, type]) -> dict[str, dict]:
    """Robot name -> built sections: the file's robot alone (``robots`` None), or each
    robot of ``[sweep] robot`` with its own defaults (``docs/robots.md``) under the
    file's values."""
    if robots is None:
        n_joints = with_robot_defaults(doc, schema)
        sections = build_sections(doc, schema)
        check_joint_count(scenario_from_sections(sections), n_joints)
        return {sections["robot"].label: sections}
    names = robots if isinstance(robots, list) else [robots]
    if not names or isinstance(robots, Mapping):
        raise bad("sweep.robot", f"a list of robot names among {list(ROBOT_NAMES)}", robots)
    table = doc.get("robot", {})
    if isinstance(table, Mapping) and ("name" in table or table.get("urdf")):
        raise bad("robot.name", "no [robot] name or urdf with [sweep] robot (the sweep names "
                  "the robots)", table.get("urdf") or table.get("name"))
    out = {}
    for name in names:
        name = check_choice("sweep.robot", name, ROBOT_NAMES)
        one = {k: dict(v) if isinstance(v, Mapping) else v for k, v in doc.items()}
        one["robot"] = {**(table if isinstance(table, Mapping) else {}), "name": name}
        out[name] = robot_sections(one, None, schema)[name]
    return out
