"""Generate the roboticstoolbox reference data for the PUMA 560 tests.

Run from the repository root with the test dependencies installed::

    python tools/make_reference_rtb.py

It writes ``tests/data/puma560_rtb_reference.npz``, which the tests read; rerun it only
to refresh the reference (e.g. for a new roboticstoolbox version) and commit the result.
roboticstoolbox-python's ``models.DH.Puma560`` computes, on ``N_STATES`` random states
drawn from one seeded generator,

- ``q`` uniform inside the joint limits ``qlim`` (rad), ``qd ~ U(-2, 2)`` rad/s,
  ``qdd ~ U(-5, 5)`` rad/s^2, ``tau ~ U(-20, 20)`` N m;
- ``rne(q, qd, qdd)``, ``inertia(q)``, ``coriolis(q, qd)``, ``gravload(q)``,
  ``friction(qd)`` and ``accel(q, qd, tau)``,

for two models: ``full`` (``Puma560()`` as shipped: motor inertia and friction) and
``rigid`` (``nofriction(coulomb=True, viscous=True)`` and every link's ``Jm`` set to 0:
rigid bodies only). Arrays are stored as ``<model>_<quantity>``, e.g. ``rigid_accel``,
each call made state by state (roboticstoolbox's batch layouts differ between
functions). The script's name, seed and the library versions are stored beside them.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import roboticstoolbox as rtb

SEED = 20240531
N_STATES = 50
QD_MAX_RAD_S = 2.0
QDD_MAX_RAD_S2 = 5.0
TAU_MAX_N_M = 20.0
OUTPUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "puma560_rtb_reference.npz"

# rne's C extension and its pure-Python version must agree before we trust either;
# both sum the same terms in a different order, so agreement is to rounding (N m).
_RNE_CROSS_CHECK_ATOL_N_M = 1e-10


def rigid_puma560() -> rtb.DHRobot:
    """``Puma560`` without friction and without motor (armature) inertia."""
    robot = rtb.models.DH.Puma560().nofriction(coulomb=True, viscous=True)
    for link in robot.links:
        link.Jm = 0.0  # the setter marks the C copy of the model stale
    return robot


def states(robot: rtb.DHRobot, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Random states: q inside the limits, qd, qdd and tau uniform (SI units)."""
    lo, hi = robot.qlim
    n = robot.n
    return {
        "q": rng.uniform(lo, hi, size=(N_STATES, n)),
        "qd": rng.uniform(-QD_MAX_RAD_S, QD_MAX_RAD_S, size=(N_STATES, n)),
        "qdd": rng.uniform(-QDD_MAX_RAD_S2, QDD_MAX_RAD_S2, size=(N_STATES, n)),
        "tau": rng.uniform(-TAU_MAX_N_M, TAU_MAX_N_M, size=(N_STATES, n)),
    }


def reference(robot: rtb.DHRobot, x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The six quantities, one state at a time."""
    out: dict[str, list[np.ndarray]] = {k: [] for k in
                                        ("rne", "inertia", "coriolis", "gravload",
                                         "friction", "accel")}
    for q, qd, qdd, tau in zip(x["q"], x["qd"], x["qdd"], x["tau"]):
        rne = robot.rne(q, qd, qdd)
        rne_py = robot.rne_python(q, qd, qdd)
        if not np.allclose(rne, rne_py, rtol=0.0, atol=_RNE_CROSS_CHECK_ATOL_N_M):
            raise RuntimeError(f"rne and rne_python disagree: {rne} vs {rne_py}")
        out["rne"].append(rne)
        out["inertia"].append(robot.inertia(q))
        out["coriolis"].append(robot.coriolis(q, qd))
        out["gravload"].append(robot.gravload(q))
        out["friction"].append(robot.friction(qd))
        out["accel"].append(robot.accel(q, qd, tau))
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def main() -> int:
    rng = np.random.default_rng(SEED)
    full = rtb.models.DH.Puma560()
    x = states(full, rng)
    data: dict[str, np.ndarray] = dict(x)
    for name, robot in (("full", full), ("rigid", rigid_puma560())):
        for key, value in reference(robot, x).items():
            data[f"{name}_{key}"] = value
    data["gravity"] = np.asarray(full.gravity, dtype=float)
    data["script"] = np.array("tools/make_reference_rtb.py")
    data["seed"] = np.array(SEED)
    data["roboticstoolbox_version"] = np.array(rtb.__version__)
    data["numpy_version"] = np.array(np.__version__)
    OUTPUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUTPUT.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **data)
    os.replace(tmp, OUTPUT)
    print(f"wrote {OUTPUT} ({N_STATES} states, roboticstoolbox {rtb.__version__})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
