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

A controller or observer whose step is a compiled per-robot kernel may also offer it
through one optional method, ``compiled_tick``, returning a :class:`CompiledController`
or :class:`CompiledObserver` (or None where it has none for this loop): then
:func:`robofdc.sim.simulate` runs the whole loop compiled
(:mod:`robofdc.sim.compiled_loop`), with the same results bit for bit. Objects without
it run the Python loop, tick by tick, through the protocol methods.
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


class CompiledController(NamedTuple):
    """A controller's compiled tick, what ``controller.compiled_tick(dt, feedback)`` returns.

    ``feedback`` (bool) says whether the loop has a feedback observer; ``dt`` is the
    control period, s. The compiled loop calls, for run ``r`` at every tick::

        tick(params, state, r, y, est, q_ref, qd_ref, qdd_ref, tau)

    with ``state`` the batch state that ``controller.init`` returned (its arrays have
    a leading axis ``n_runs``; ``tick`` updates row ``r`` in place, to what
    ``controller.step`` would return), ``y`` the run's measurement, ``est`` the feedback
    observer's output as a tuple of six rows in :class:`ObserverOutput` order (rows of
    ``y`` when there is no feedback observer), the reference rows and ``tau`` the row to
    write the torque into; every row of shape (n_joints,), float64.

    Attributes
    ----------
    tick : numba dispatcher
        The compiled function above (``numba.njit``, ``cache=True``).
    params : tuple
        Its first argument: everything fixed over the run (model, gains, ``dt``).
    """

    tick: Any
    params: tuple


class CompiledObserver(NamedTuple):
    """An observer's compiled tick, what ``observer.compiled_tick(dt)`` returns.

    For run ``r`` at every tick the compiled loop calls
    ``output(params, state, r, y, out)``, which writes the run's
    :class:`ObserverOutput` (what ``observer.output`` gives) into ``out``, a tuple of six
    rows in field order, then ``step(params, state, r, y, tau)``, which advances row
    ``r`` of the batch state of ``observer.init`` in place, as ``observer.step`` would.
    Rows are of shape (n_joints,), float64; ``dt`` is the sample period, s.

    Attributes
    ----------
    output, step : numba dispatcher
        The compiled functions above (``numba.njit``, ``cache=True``).
    params : tuple
        Their first argument: everything fixed over the run (model, gains, ``dt``).
    """

    output: Any
    step: Any
    params: tuple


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
