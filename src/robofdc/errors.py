"""Errors raised on bad input.

Every message is one line that names the parameter, what was expected and what was
given, so that the command line can print it as is and exit with code 2.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """Invalid parameter, configuration or input file."""


def bad(name: str, expected: str, given: object) -> ConfigError:
    """Build a :class:`ConfigError` in the project's one-line format.

    Parameters
    ----------
    name : str
        Parameter name as the user wrote it (e.g. ``"--duration"``, ``"fault.joint"``).
    expected : str
        What would have been accepted.
    given : object
        What was given; formatted with ``repr``.
    """
    return ConfigError(f"{name}: expected {expected}, got {given!r}")
