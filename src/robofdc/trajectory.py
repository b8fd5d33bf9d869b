"""Sinusoidal joint references (the paper's "sinusoidal signals for all joints").

``q_ref(t) = offset + amplitude * sin(2*pi*frequency*t + phase)`` per joint, with its
exact first and second time derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from robofdc.errors import bad
from robofdc.params import check_vector, param, set_field

N_JOINTS = 6


class Reference(NamedTuple):
    """Reference position, velocity and acceleration.

    Attributes
    ----------
    q, qd, qdd : ndarray of shape (..., n_joints)
        rad, rad/s, rad/s^2.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class SinusoidTrajectory:
    """Sinusoidal reference on every joint.

    Defaults move the PUMA 560 around roboticstoolbox's nominal pose ``qn``
    (0, 45, -180, 0, 45, 0) deg with distinct frequencies per joint, so that every
    joint and every coupling term is excited, well inside the joint limits.
    """

    amplitude_deg: tuple[float, ...] = param(
        (30.0, 20.0, 20.0, 30.0, 20.0, 30.0), "deg", "sinusoid amplitude per joint")
    frequency_hz: tuple[float, ...] = param(
        (0.25, 0.20, 0.30, 0.35, 0.40, 0.45), "Hz", "sinusoid frequency per joint")
    phase_deg: tuple[float, ...] = param(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), "deg", "sinusoid phase per joint")
    offset_deg: tuple[float, ...] = param(
        (0.0, 45.0, -180.0, 0.0, 45.0, 0.0), "deg", "sinusoid centre per joint")

    def __post_init__(self) -> None:
        set_field(self, "amplitude_deg", check_vector("amplitude_deg", self.amplitude_deg,
                                                      N_JOINTS, low=0.0))
        set_field(self, "frequency_hz", check_vector("frequency_hz", self.frequency_hz,
                                                     N_JOINTS, low=0.0, high=50.0))
        set_field(self, "phase_deg", check_vector("phase_deg", self.phase_deg, N_JOINTS))
        set_field(self, "offset_deg", check_vector("offset_deg", self.offset_deg, N_JOINTS))

    def check_limits(self, q_min: np.ndarray, q_max: np.ndarray) -> None:
        """Raise ConfigError if the reference leaves ``[q_min, q_max]`` (rad, shape (n,))."""
        off = np.deg2rad(self.offset_deg)
        amp = np.deg2rad(self.amplitude_deg)
        for j in range(N_JOINTS):
            if off[j] - amp[j] < q_min[j] or off[j] + amp[j] > q_max[j]:
                raise bad(f"trajectory (joint {j + 1})",
                          f"offset +- amplitude inside [{np.rad2deg(q_min[j]):.0f}, "
                          f"{np.rad2deg(q_max[j]):.0f}] deg",
                          f"{self.offset_deg[j]:g} +- {self.amplitude_deg[j]:g} deg")

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at times ``t``.

        Parameters
        ----------
        t : ndarray of shape (...)
            Time, s.

        Returns
        -------
        Reference
            Arrays of shape ``t.shape + (6,)``.
        """
        t = np.asarray(t, dtype=float)[..., None]
        amp = np.deg2rad(self.amplitude_deg)
        w = 2.0 * np.pi * np.asarray(self.frequency_hz)
        arg = w * t + np.deg2rad(self.phase_deg)
        s, c = np.sin(arg), np.cos(arg)
        q = np.deg2rad(self.offset_deg) + amp * s
        return Reference(q, amp * w * c, -amp * w * w * s)
