"""The two plug-in contracts of the closed loop: controllers and observers.

Both are objects holding *parameters only* (frozen dataclasses); their state is an
explicit value (a ``NamedTuple`` of arrays) passed in and returned by pure step
methods, so that batching, compiled kernels and time loops are built once, in
:func:`robofdc.sim.simulate` and :func:`robofdc.sim.run_observer`. Every array has a
leading batch axis ``n_runs``; one run is a batch of one.

Order within control tick ``k`` (see ``docs/architecture.md``)::

    y_k             = measure(q(t_k))
    out_k           = observer.output(obs_state, y_k)
    ctl_state, tau_k = controller.step(ctl_state, y_k, ref_k, out_k, dt)
    obs_state       = observer.step(obs_state, y_k, tau_meas_k, dt)
    plant: q(t_k) -> q(t_k+1) under tau_k + actuator fault (zero-order hold)
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from robofdc.trajectory import Reference


class ObserverOutput(NamedTuple):
    """What an observer reports at one tick (or, stacked, over a run).

    Attributes
    ----------
    position : ndarray of shape (n_runs, n_joints)
        Position estimate ``x1_hat``, rad.
    velocity : ndarray of shape (n_runs, n_joints)
        Velocity estimate ``x2_hat``, rad/s.
    fault : ndarray of shape (n_runs, n_joints)
        Fault (lumped disturbance torque) estimate ``Theta_hat``, N*m.
    position_residual : ndarray of shape (n_runs, n_joints)
        ``y - y_hat`` (paper Eq. 22), rad.
    torque_residual : ndarray of shape (n_runs, n_joints)
        Filtered-torque (generalized-momentum) residual (paper Eq. 2-6), N*m.
    model_torque : ndarray of shape (n_runs, n_joints)
        What the observer adds to the nominal model's torque balance, ``tau_nn`` of the
        last step (NHVSO / ANHVSO; zero for observers without a network), N*m.
    """

    position: np.ndarray
    velocity: np.ndarray
    fault: np.ndarray
    position_residual: np.ndarray
    torque_residual: np.ndarray
    model_torque: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """A joint-torque controller."""

    name: str

    def init(self, y0: np.ndarray, ref0: Reference, dt: float) -> Any:
        """Initial state from the first measurement ``y0`` (n_runs, n) and reference."""

    def step(self, state: Any, y: np.ndarray, ref: Reference, est: ObserverOutput | None,
             dt: float) -> tuple[Any, np.ndarray]:
        """New state and the torque ``tau`` (n_runs, n), N*m, to hold over the next period."""


@runtime_checkable
class Observer(Protocol):
    """A state and fault observer driven by measured position and torque."""

    name: str

    def init(self, y0: np.ndarray, dt: float) -> Any:
        """Initial state from the first measurement ``y0`` (n_runs, n), rad."""

    def output(self, state: Any, y: np.ndarray) -> ObserverOutput:
        """Estimates and residuals at the current tick, from the state and ``y``."""

    def step(self, state: Any, y: np.ndarray, tau: np.ndarray, dt: float) -> Any:
        """State at the next tick, given ``y`` and the torque ``tau`` (N*m) of this tick."""
