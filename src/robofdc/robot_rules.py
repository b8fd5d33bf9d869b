"""Defaults derived from the robot, for every robot but the PUMA 560.

The PUMA 560's defaults (the reference around its nominal pose, the paper's fault
sizes, the observer and controller gains) are the literals of their sections and
stay exactly as they are. For another robot, :func:`robot_defaults` gives the values
of the configuration keys that depend on the robot, by the rules below; a value the
configuration file or a flag states wins over them. ``docs/robots.md`` argues each
rule.

* **Reference** (``[trajectory]``): centre of each joint's range, amplitude
  :data:`AMPLITUDE_FRACTION` of the half-range capped at :data:`AMPLITUDE_CAP_DEG`
  and at what keeps the family's fastest member (amplitude and frequency both
  x 1.25) under :data:`SPEED_FRACTION` of the joint's speed limit; frequencies
  ``0.20 + 0.05 j`` Hz (distinct per joint, the PUMA 560's band).
* **Torque scale** ``r``: the robot's gravity torque scale over the PUMA 560's
  (:func:`gravity_scale`, the largest ``|g(q)|`` over poses inside the limits).
  The actuator fault and the torque noise are the PUMA 560's times ``r``: the same
  share of the load the drives carry, and the same fault-to-noise ratio (20).
* **Inverse-inertia scale** ``rho``: the largest eigenvalue of ``M^-1`` at the
  reference centre over the PUMA 560's at its own (about ``1 / M_jj`` of the
  lightest joint). A torque-level switching or fuzzy gain ``k`` moves the lightest
  joint by ``k lambda_max(M^-1)`` (rad/s^2) each tick; the VSO switching gain and
  the fuzzy controller's output gain and integral clamp are the PUMA 560's divided
  by ``rho``, so that the chattering they cause on the lightest joint is the PUMA
  560's (a gain fitted to a 4 kg m^2 joint drives a 0.007 kg m^2 wrist into a
  limit cycle far beyond its effort limit). The clamp is also kept under a quarter
  of the smallest effort limit.
* **Disturbance acceleration scale** ``a = r rho``: the observers' Lipschitz bounds
  (rad/s^3: the rate of change of a disturbance *acceleration*, a torque through
  ``M^-1``) are the PUMA 560's times ``a``.
* Everything stated per unit of acceleration or angle (controller bandwidths and
  switching gains, encoder noise, sensor fault, boundary layers) is the PUMA
  560's: the computed-torque structure multiplies them by the nominal ``M``, so
  the torque they ask scales with the robot by itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robofdc.faults import ACTUATOR_DEFAULT_NM
from robofdc.robots import RobotModel, puma560
from robofdc.trajectory import SinusoidTrajectory

__all__ = ["AMPLITUDE_CAP_DEG", "AMPLITUDE_FRACTION", "PUMA_DEFAULTS", "SPEED_FRACTION",
           "gravity_scale", "reference", "robot_defaults"]

#: Reference amplitude as a fraction of each joint's half-range.
AMPLITUDE_FRACTION = 0.25
#: Largest reference amplitude, deg (the PUMA 560's largest).
AMPLITUDE_CAP_DEG = 30.0
#: Share of a joint's speed limit the fastest member of the reference family may use.
SPEED_FRACTION = 0.5
#: Largest factors of the default reference family (``amplitude_scale``,
#: ``frequency_scale`` of :class:`robofdc.trajectory.SinusoidTrajectory`).
_FAMILY_TOP = 1.25
#: Poses drawn (seed 0) inside the joint limits for the gravity torque scale.
_POSES = 256
#: The PUMA 560 defaults that the rules scale: their sections' defaults, on higher
#: floors ([noise], [observers], [control]; a test checks that they agree).
PUMA_DEFAULTS = {"position_noise_deg": 0.001, "torque_noise_Nm": 0.01, "vso_mu3": 50.0,
                 "hvso_lipschitz": 100.0, "nhvso_lipschitz": 30.0, "fuzzy_u_gain": 1.0,
                 "fuzzy_pi_limit_Nm": 30.0}


def reference(robot: RobotModel) -> dict[str, tuple[float, ...]]:
    """The default ``[trajectory]`` reference of ``robot`` (module notes): keys
    ``offset_deg``, ``amplitude_deg``, ``frequency_hz``, ``phase_deg``, one value per joint."""
    n = robot.n_joints
    centre = 0.5 * (robot.q_min + robot.q_max)
    half = 0.5 * (robot.q_max - robot.q_min)
    freq = 0.20 + 0.05 * np.arange(n)
    amp = np.minimum(AMPLITUDE_FRACTION * half, np.deg2rad(AMPLITUDE_CAP_DEG))
    # fastest member: amplitude and frequency both at the family's top factor
    speed = SPEED_FRACTION * robot.qd_max / (_FAMILY_TOP ** 2 * 2.0 * np.pi * freq)
    amp = np.minimum(amp, speed)
    return {"offset_deg": _round(np.rad2deg(centre)), "amplitude_deg": _round(np.rad2deg(amp)),
            "frequency_hz": _round(freq), "phase_deg": (0.0,) * n}


def gravity_scale(robot: RobotModel) -> float:
    """Largest gravity torque ``max_j |g_j(q)|``, N*m, over :data:`_POSES` poses drawn
    uniformly inside the joint limits (seed 0) and the centre of the ranges."""
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.q_min, robot.q_max, size=(_POSES, robot.n_joints))
    q = np.vstack([q, 0.5 * (robot.q_min + robot.q_max)])
    return float(np.abs(robot.gravity(q)).max())


def _inverse_inertia(robot: RobotModel, q: np.ndarray) -> float:
    """Largest eigenvalue of ``M(q)^-1``, 1/(kg m^2)."""
    return float(1.0 / np.linalg.eigvalsh(robot.mass_matrix(q)).min())


def robot_defaults(robot: RobotModel) -> dict[str, dict[str, Any]]:
    """Configuration values by section and key that follow from ``robot`` (module notes).

    Returns
    -------
    dict
        ``{section: {key: value}}`` for ``trajectory``, ``fault``, ``noise``,
        ``observers``, ``control`` and ``diagnosis``. (The configuration layer uses
        them for every robot but the PUMA 560, whose defaults are the sections' own.)
    """
    ref = reference(robot)
    puma = puma560(motor_inertia=True, friction=True)
    r = gravity_scale(robot) / gravity_scale(puma)
    rho = (_inverse_inertia(robot, np.deg2rad(ref["offset_deg"]))
           / _inverse_inertia(puma, np.deg2rad(SinusoidTrajectory().offset_deg)))
    a = r * rho
    n = robot.n_joints
    tau_floor = float(np.min(robot.tau_max))
    return {
        "trajectory": ref,
        "fault": {"actuator_Nm": _sig(ACTUATOR_DEFAULT_NM * r)},
        "noise": {"position_deg": (PUMA_DEFAULTS["position_noise_deg"],) * n,
                  "torque_Nm": (_sig(PUMA_DEFAULTS["torque_noise_Nm"] * r),) * n},
        "observers": {"vso_mu3": _sig(PUMA_DEFAULTS["vso_mu3"] / rho),
                      "hvso_lipschitz": _sig(PUMA_DEFAULTS["hvso_lipschitz"] * a),
                      "nhvso_lipschitz": _sig(PUMA_DEFAULTS["nhvso_lipschitz"] * a)},
        "control": {"fuzzy_u_gain": _sig(PUMA_DEFAULTS["fuzzy_u_gain"] / rho),
                    "fuzzy_pi_limit_Nm": _sig(min(PUMA_DEFAULTS["fuzzy_pi_limit_Nm"] / rho,
                                                  0.25 * tau_floor))},
        "diagnosis": {"fault_joints": tuple(range(1, n + 1))},
    }


def _round(values: np.ndarray) -> tuple[float, ...]:
    """Values as written in a configuration (4 significant figures: no false precision)."""
    return tuple(_sig(v) for v in np.asarray(values, dtype=float))


def _sig(value: float) -> float:
    return float(f"{float(value):.4g}")
