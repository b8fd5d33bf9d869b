"""Frozen parameter dataclasses built from plain mappings (TOML tables, CLI flags).

Every parameter dataclass of robofdc declares its fields with :func:`param`, which
records the unit and a one-line description. :func:`from_mapping` builds such a class
from a mapping, refusing unknown keys and turning every validation failure into a
one-line :class:`~robofdc.errors.ConfigError` that names the key as the user wrote it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

import numpy as np

from robofdc.errors import ConfigError, bad

T = TypeVar("T")


def param(default: Any, unit: str, doc: str) -> Any:
    """A dataclass field with a documented unit (``"-"`` for dimensionless)."""
    if isinstance(default, (list, dict, np.ndarray)):
        raise TypeError("mutable defaults must be tuples")
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc})


def describe(cls: type) -> list[tuple[str, str, str, Any]]:
    """``(name, unit, doc, default)`` of every field of a parameter dataclass."""
    out = []
    for f in dataclasses.fields(cls):
        out.append((f.name, f.metadata.get("unit", ""), f.metadata.get("doc", ""), f.default))
    return out


def from_mapping(cls: type[T], mapping: Mapping[str, Any] | None, section: str) -> T:
    """Build ``cls`` from ``mapping``; unknown keys and invalid values raise ConfigError.

    Parameters
    ----------
    cls : type
        A frozen parameter dataclass.
    mapping : mapping or None
        Values by field name; missing fields keep their defaults.
    section : str
        Prefix for error messages (e.g. ``"fault"`` gives ``"fault.joint: ..."``).
    """
    mapping = dict(mapping or {})
    names = {f.name for f in dataclasses.fields(cls)}
    for key in mapping:
        if key not in names:
            raise bad(f"{section}.{key}" if section else key,
                      f"one of {sorted(names)}", key) from None
    try:
        return cls(**mapping)
    except ConfigError as exc:
        msg = str(exc)
        if section and not msg.startswith(section + "."):
            msg = f"{section}.{msg}"
        raise ConfigError(msg) from None
    except TypeError as exc:  # wrong type for a field that has no explicit check
        raise ConfigError(f"{section}: {exc}") from None


# --- validators used in __post_init__ of parameter classes -------------------------

def check_real(name: str, value: Any, *, low: float | None = None, high: float | None = None,
               low_open: bool = False, allow_zero: bool = True) -> float:
    """A finite real number inside ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise bad(name, "a real number", value)
    v = float(value)
    if not math.isfinite(v):
        raise bad(name, "a finite real number", value)
    if low is not None and (v < low or (low_open and v == low)):
        op = ">" if low_open else ">="
        raise bad(name, f"a number {op} {low:g}", value)
    if high is not None and v > high:
        raise bad(name, f"a number <= {high:g}", value)
    if not allow_zero and v == 0.0:
        raise bad(name, "a non-zero number", value)
    return v


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """An integer inside ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise bad(name, "an integer", value)
    v = int(value)
    if low is not None and v < low:
        raise bad(name, f"an integer >= {low}", value)
    if high is not None and v > high:
        raise bad(name, f"an integer <= {high}", value)
    return v


def check_vector(name: str, value: Any, n: int, *, low: float | None = None,
                 high: float | None = None, low_open: bool = False) -> tuple[float, ...]:
    """A scalar (broadcast to ``n``) or a length-``n`` sequence of finite reals."""
    if isinstance(value, (str, bytes)):
        raise bad(name, f"a number or a list of {n} numbers", value)
    if isinstance(value, (Sequence, np.ndarray)):
        items = list(value)
        if len(items) != n:
            raise bad(name, f"a number or a list of {n} numbers", value)
    else:
        items = [value] * n
    return tuple(check_real(name, v, low=low, high=high, low_open=low_open) for v in items)


def joint_count(*values: Any, default: int = 6) -> int:
    """The joint count of per-joint settings: the length of the first list among
    ``values`` (numbers are broadcast), ``default`` where all are numbers."""
    for value in values:
        if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes)):
            return max(1, len(value))
    return default


def check_interval(name: str, value: Any, *, low: float | None = None,
                   high: float | None = None) -> tuple[float, float]:
    """A ``[min, max]`` pair of finite reals with ``low <= min <= max <= high``.

    ``min == max`` (a zero-width interval) is allowed; the message names the whole pair.
    """
    bounds = f"{low:g} <= min <= max" if low is not None else "min <= max"
    if high is not None:
        bounds += f" <= {high:g}"
    expected = f"[min, max] with {bounds}"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
            or len(value) != 2:
        raise bad(name, expected, value)
    items = list(value)
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(v)):
            raise bad(name, expected + " (finite numbers)", items)
    lo, hi = float(items[0]), float(items[1])
    if lo > hi or (low is not None and lo < low) or (high is not None and hi > high):
        raise bad(name, expected, items)
    return lo, hi


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise bad(name, f"one of {list(choices)}", value)
    return value


def check_bool(name: str, value: Any) -> bool:
    """A boolean (``true`` / ``false`` in TOML)."""
    if not isinstance(value, (bool, np.bool_)):
        raise bad(name, "true or false", value)
    return bool(value)


def set_field(obj: Any, name: str, value: Any) -> None:
    """Assign a normalised value to a field of a frozen dataclass in ``__post_init__``."""
    object.__setattr__(obj, name, value)
