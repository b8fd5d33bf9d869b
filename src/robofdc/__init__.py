"""robofdc: model-based fault diagnosis and fault-tolerant control of robot manipulators."""

from __future__ import annotations

__version__ = "0.1.0"
