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
    if not name.isprintable():  # a key read from a file may hold control characters
        name = ascii(name)[1:-1]
    return ConfigError(f"{name}: expected {expected}, got {given!r}")


def one_line(message: str) -> str:
    """``message`` with any line break (including ``\x85``, ``\u2028``) made a space."""
    return " ".join(message.splitlines())
