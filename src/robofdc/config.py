"""TOML configuration files.

A configuration is a TOML document whose tables are the sections of a schema: a
mapping from section name to a parameter dataclass (:mod:`robofdc.params`). Every
command declares its schema, the scenario sections (:data:`SCENARIO_SECTIONS`) plus its
own; unknown sections and keys are refused with a one-line error. Every key, its unit,
description and default are listed by ``robofdc config`` (see :func:`describe_schema`).

Example::

    [simulation]
    duration_s = 3.0
    rate_hz = 1000.0

    [fault]
    kind = "actuator"
    joint = 2
    actuator_Nm = 0.2
    onset_s = 1.0
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robofdc.errors import ConfigError, bad, one_line
from robofdc.faults import FaultSpec
from robofdc.params import describe, from_mapping
from robofdc.scenario import (BaselineControl, ModelMismatch, NoiseSpec, RobotSpec, Scenario,
                              SimulationSettings, check_joint_count)
from robofdc.trajectory import N_JOINTS, SinusoidTrajectory

#: Sections shared by every command, in :class:`~robofdc.scenario.Scenario` field order.
SCENARIO_SECTIONS: dict[str, type] = {
    "simulation": SimulationSettings,
    "trajectory": SinusoidTrajectory,
    "fault": FaultSpec,
    "noise": NoiseSpec,
    "model": ModelMismatch,
    "controller": BaselineControl,
    "robot": RobotSpec,
}
#: Keys that hold one value per joint: a number there is broadcast to the robot's joints.
PER_JOINT_KEYS: dict[str, tuple[str, ...]] = {
    "trajectory": ("amplitude_deg", "frequency_hz", "phase_deg", "offset_deg"),
    "noise": ("position_deg", "torque_Nm"),
}


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; unreadable or malformed files raise ConfigError."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise bad("--config", "a readable TOML file", str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise bad("--config", "a readable TOML file", f"{path} ({exc.__class__.__name__})") from None
    except tomllib.TOMLDecodeError as exc:
        raise bad("--config", "valid TOML", f"{path}: {exc}") from None


def _reject_nan(value: Any, where: str) -> None:
    if isinstance(value, float) and math.isnan(value):
        raise bad(where, "a finite number", value)
    if isinstance(value, list):
        for v in value:
            _reject_nan(v, where)


def build_sections(doc: Mapping[str, Any], schema: Mapping[str, type]) -> dict[str, Any]:
    """One parameter object per schema section, defaults where the document is silent."""
    out: dict[str, Any] = {}
    for name in doc:
        if name not in schema:
            raise bad(name, f"a section among {list(schema)}", name)
        if not isinstance(doc[name], Mapping):
            raise bad(name, "a TOML table [" + name + "]", doc[name])
    for name, cls in schema.items():
        table = dict(doc.get(name, {}))
        for key, value in table.items():
            _reject_nan(value, f"{name}.{key}")
        out[name] = from_mapping(cls, table, name)
    return out


def override(doc: dict[str, Any], section: str, values: Mapping[str, Any]) -> None:
    """Put ``values`` over ``doc[section]`` (in place; a section that is not a table is
    replaced)."""
    table = doc.get(section, {})
    doc[section] = {**(table if isinstance(table, Mapping) else {}), **values}


def scenario_from_sections(sections: Mapping[str, Any]) -> Scenario:
    """The :class:`Scenario` of built sections (extra sections are ignored)."""
    return Scenario(**{k: sections[k] for k in SCENARIO_SECTIONS})


def load_scenario(path: str | Path | None, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                  schema: Mapping[str, type] = SCENARIO_SECTIONS) -> tuple[Scenario, dict[str, Any]]:
    """Read a configuration (or the defaults when ``path`` is None) and apply overrides.

    Parameters
    ----------
    path : path or None
        TOML file.
    overrides : mapping of section -> mapping of key -> value
        Values that win over the file (the CLI's flags).
    schema : mapping
        Sections accepted (the scenario sections plus the command's own).

    Returns
    -------
    scenario : Scenario
    sections : dict
        Every section object of ``schema``, by name.
    """
    doc: dict[str, Any] = read_toml(path) if path is not None else {}
    for sec, values in (overrides or {}).items():
        table = dict(doc.get(sec, {}))
        table.update({k: v for k, v in values.items() if v is not None})
        doc[sec] = table
    return scenario_from_doc(doc, schema)


def scenario_from_doc(doc: dict[str, Any], schema: Mapping[str, type] = SCENARIO_SECTIONS
                      ) -> tuple[Scenario, dict[str, Any]]:
    """The scenario and sections of a parsed document (defaults of its ``[robot]``
    where it is silent; :func:`with_robot_defaults` changes ``doc`` in place)."""
    n_joints = with_robot_defaults(doc, schema)
    sections = build_sections(doc, schema)
    scenario = scenario_from_sections(sections)
    check_joint_count(scenario, n_joints)
    return scenario, sections


def with_robot_defaults(doc: dict[str, Any], schema: Mapping[str, type]) -> int:
    """Put the defaults of ``doc``'s robot, where it is not the PUMA 560
    (:mod:`robofdc.robot_rules`), under ``doc``'s own values (in place) and broadcast
    its per-joint numbers to the robot's joints.

    Returns
    -------
    int
        The robot's joint count (the PUMA 560's 6 without loading it: its defaults
        are the sections' own).
    """
    table = doc.get("robot", {})
    if not isinstance(table, Mapping):
        raise bad("robot", "a TOML table [robot]", table)
    spec = from_mapping(RobotSpec, table, "robot")
    n = N_JOINTS
    if not spec.is_puma560:
        robot = load_robot(spec)
        from robofdc.robot_rules import robot_defaults  # Pinocchio is loaded by now
        for sec, values in robot_defaults(robot).items():
            if sec in schema and isinstance(doc.get(sec, {}), Mapping):
                doc[sec] = {**values, **doc.get(sec, {})}
        n = robot.n_joints
    for sec, keys in PER_JOINT_KEYS.items():
        table = doc.get(sec)
        if not isinstance(table, Mapping):
            continue
        for key in set(keys) & set(table):
            value = table[key]
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                table = {**table, key: [value] * n}
            elif isinstance(value, (list, tuple)) and len(value) != n:
                raise bad(f"{sec}.{key}", f"a number or a list of {n} numbers (the joints "
                          f"of robot {spec.label})", list(value))
        doc[sec] = table
    return n


def load_robot(spec: RobotSpec):
    """``spec.load()``, its refusal as one line ``robot.<key>: expected ..., got ...``."""
    try:
        return spec.load()
    except ConfigError as exc:
        key = "robot.urdf" if spec.urdf else "robot.name"
        what = str(exc)
        head, _, rest = what.partition(": ")
        if head.startswith("robot '") and rest:  # "robot 'path': what[; expected ...]"
            what = rest
        what, _, expected = what.partition("; expected ")
        expected = expected or "a URDF file of revolute joints with limits"
        raise ConfigError(one_line(f"{key}: expected {expected}, got {spec.label!r} "
                                   f"({what})")) from None


def as_dict(obj: Any) -> Any:
    """A parameter object (or a mapping of them) as plain TOML/JSON-ready data."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: as_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {k: as_dict(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [as_dict(v) for v in obj]
    return obj


def describe_schema(schema: Mapping[str, type] = SCENARIO_SECTIONS) -> str:
    """Human-readable table of every section, key, unit, default and description."""
    lines = []
    for sec, cls in schema.items():
        lines.append(f"[{sec}]")
        for name, unit, doc, default in describe(cls):
            if default is dataclasses.MISSING:
                default = "(required)"
            lines.append(f"  {name:<22} [{unit}]  default {default!r}: {doc}")
    return "\n".join(lines)


def to_toml(sections: Mapping[str, Any]) -> str:
    """Serialise section objects as TOML (lists, numbers, strings and booleans only)."""
    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        if isinstance(v, float):
            return repr(v)
        if isinstance(v, int):
            return str(v)
        raise ConfigError(f"cannot write {v!r} to TOML")
    out = []
    for sec, obj in sections.items():
        out.append(f"[{sec}]")
        for k, v in as_dict(obj).items():
            out.append(f"{k} = {fmt(v)}")
        out.append("")
    return "\n".join(out)
