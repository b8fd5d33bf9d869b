"""The three-layer torque network of the NHVSO / ANHVSO (paper Eq. 13-15).

One hidden layer with the bipolar sigmoid ``g(x) = 2 / (1 + exp(-x)) - 1 = tanh(x/2)``
(Eq. 13, whose printed ``exp(x)`` lost its minus; ``g' = (1 - g^2) / 2``, Eq. 14) and a
linear output per joint (Eq. 15). It supplies the model torque the nominal model gets
wrong (friction is not in the nominal model; link masses and inertias are 5 % off)::

    tau_nn(q, qd, tau) ~ M_nom(q) qdd + C_nom(q, qd) qd + g_nom(q) - friction_nom(qd) - tau

so that ``M_nom qdd + C_nom qd + g_nom - friction_nom = tau + tau_nn`` holds on
fault-free data. It is trained offline by backpropagation (scikit-learn's
``MLPRegressor(activation="tanh")``, whose hidden unit ``tanh(a)`` is ``g(2a)``: the
exported first-layer weights are doubled) on fault-free runs only, so that it cannot
learn a fault away, and is frozen afterwards.

Inputs (``n_in = 4 n``, 24 for the PUMA 560): joint position, velocity, the smooth
sign feature ``tanh(qd / v_sign)`` and the torque the observers read, ``tau``.

* The sign feature: Coulomb friction is discontinuous in velocity, and a smooth network
  of modest size cannot otherwise represent the step.
* The torque (a departure from the paper's ``tau_nn(q, qd)``): near a velocity
  reversal a joint *sticks*, and static friction then balances whatever torque the
  rest of the dynamics leaves, ``friction = -(tau - h)``, a function of ``tau`` that no
  function of ``(q, qd)`` represents; and the 5 % mass error ``Delta M qdd`` is, through
  ``qdd ~ M^-1 (tau - h)``, a function of ``tau`` too. On one fixed reference a
  ``(q, qd)`` network can memorise the stick torques along the path (it learns where in
  the run it is); over a family of motions it cannot, and the observers built on it
  leave 4-11 N*m fault-free residuals on joints 1-3 (``docs/diagnosis.md``, "The torque
  network over varied motion"). A fault does not enter the commanded torque directly
  (only through the controller's response to the motion it changes), and the network is
  trained on fault-free runs only, so it does not learn the fault away: the share of an
  actuator fault it absorbs is measured there.

The target is computed from measured signals only: ``q, qd, qdd`` from a non-causal
Savitzky-Golay smoothing of the measured position ``y`` (offline), and the torque the
observers read, smoothed by the same filter (so that target and input carry the same
delay-free low-pass).  

Weights are saved as ``.npz`` with ``allow_pickle=False``; nothing is pickled.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

import numba as nb
import numpy as np

from robofdc import dynamics as dyn
from robofdc.errors import ConfigError, bad

__all__ = ["TorqueNetwork", "train_torque_network", "bipolar_sigmoid", "network_features",
           "smooth_derivatives", "keep_predictive_joints"]


def bipolar_sigmoid(x: np.ndarray) -> np.ndarray:
    """Eq. 13: ``g(x) = 2 / (1 + exp(-x)) - 1`` (computed as ``tanh(x/2)``)."""
    return np.tanh(0.5 * np.asarray(x, dtype=float))


@dataclass(frozen=True, eq=False)
class TorqueNetwork:
    """Weights of the torque network (Eq. 15), evaluated by :func:`network_torque`.

    Attributes
    ----------
    x_mean, x_scale : ndarray of shape (n_in,)
        Input standardisation: ``u = (x - x_mean) / x_scale``.
    w1 : ndarray of shape (n_hidden, n_in)
        First-layer weights ``omega^1`` (on the standardised input).
    b1 : ndarray of shape (n_hidden,)
        First-layer biases ``b^1``.
    w2 : ndarray of shape (n_joints, n_hidden)
        Second-layer weights ``omega^2``.
    b2 : ndarray of shape (n_joints,)
        Output biases ``b^2``.
    y_mean, y_scale : ndarray of shape (n_joints,)
        Output de-standardisation: ``tau_nn = y_mean + y_scale * (w2 g(w1 u + b1) + b2)``, N*m.
    v_sign : ndarray of shape (1,)
        Velocity scale of the sign feature ``tanh(qd / v_sign)``, rad/s.
    x_lo, x_hi : ndarray of shape (3 n_joints,)
        Range of ``(q, qd, tau)`` seen in training (rad, rad/s, N*m); inputs are clipped
        to it, so the network never extrapolates (its output stays in the trained range
        when an observer's estimate is off, e.g. during its start-up transient, or a
        faulty run's torque leaves the fault-free range).
    """

    x_mean: np.ndarray
    x_scale: np.ndarray
    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    y_mean: np.ndarray
    y_scale: np.ndarray
    v_sign: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray

    def __post_init__(self) -> None:
        for f in fields(self):
            a = np.ascontiguousarray(getattr(self, f.name), dtype=np.float64)
            if not np.all(np.isfinite(a)):
                raise bad(f"network.{f.name}", "finite numbers", "non-finite values")
            object.__setattr__(self, f.name, a)
        m, n_in = self.w1.shape
        n = self.w2.shape[0]
        ok = (self.x_mean.shape == (n_in,) and self.x_scale.shape == (n_in,)
              and self.b1.shape == (m,) and self.w2.shape == (n, m) and self.b2.shape == (n,)
              and self.y_mean.shape == (n,) and self.y_scale.shape == (n,)
              and self.v_sign.shape == (1,) and n_in == 4 * n
              and self.x_lo.shape == (3 * n,) and self.x_hi.shape == (3 * n,))
        if not ok:
            raise bad("network", "consistent weight shapes (inputs q, qd, tanh(qd / v_sign), "
                      "tau: n_in = 4 n_joints)",
                      {f.name: getattr(self, f.name).shape for f in fields(self)})
        if np.any(self.x_scale <= 0) or np.any(self.y_scale <= 0) or self.v_sign[0] <= 0:
            raise bad("network", "positive scales", "a scale <= 0")
        if np.any(self.x_lo > self.x_hi):
            raise bad("network.x_lo", "x_lo <= x_hi", "x_lo > x_hi")

    @property
    def n_hidden(self) -> int:
        """Hidden units of the network."""
        return int(self.w1.shape[0])

    @property
    def n_joints(self) -> int:
        """Joint count of the robot the network was trained on (its output size)."""
        return int(self.w2.shape[0])

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The weight arrays in the order :func:`network_torque` takes them."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def __call__(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``tau_nn`` of shape (..., n_joints), N*m, for ``q`` (rad), ``qd`` (rad/s) and
        ``tau`` (N*m), each (..., n_joints)."""
        n = self.n_joints
        q = np.clip(np.asarray(q, float), self.x_lo[:n], self.x_hi[:n])
        qd = np.clip(np.asarray(qd, float), self.x_lo[n:2 * n], self.x_hi[n:2 * n])
        tau = np.clip(np.asarray(tau, float), self.x_lo[2 * n:], self.x_hi[2 * n:])
        x = network_features(q, qd, tau, float(self.v_sign[0]))
        u = (x - self.x_mean) / self.x_scale
        h = bipolar_sigmoid(u @ self.w1.T + self.b1)
        return self.y_mean + self.y_scale * (h @ self.w2.T + self.b2)

    def save(self, path: str | Path) -> None:
        """Write the weights to ``path`` (``.npz``, no pickle)."""
        np.savez(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> "TorqueNetwork":
        """Read weights written by :meth:`save` (``allow_pickle=False``)."""
        with np.load(path, allow_pickle=False) as data:
            names = [f.name for f in fields(cls)]
            missing = [n for n in names if n not in data.files]
            if missing:
                raise ConfigError(f"{path}: expected arrays {names}, missing {missing}")
            return cls(**{n: data[n] for n in names})

    @classmethod
    def zeros(cls, n_joints: int = 6, n_hidden: int = 1) -> "TorqueNetwork":
        """A network whose output is zero (a placeholder for observers without one)."""
        n_in = 4 * n_joints
        return cls(np.zeros(n_in), np.ones(n_in), np.zeros((n_hidden, n_in)), np.zeros(n_hidden),
                   np.zeros((n_joints, n_hidden)), np.zeros(n_joints), np.zeros(n_joints),
                   np.ones(n_joints), np.ones(1), -np.ones(3 * n_joints), np.ones(3 * n_joints))


def network_features(q: np.ndarray, qd: np.ndarray, tau: np.ndarray, v_sign: float
                     ) -> np.ndarray:
    """Network input ``[q, qd, tanh(qd / v_sign), tau]`` of shape (..., 4 n_joints)."""
    return np.concatenate([q, qd, np.tanh(qd / v_sign), tau], axis=-1)


# no reference counting and no allocation (the scaled input lives on the stack): the
# observers' tick calls it once per robot and tick, the real-time loop included
@nb.njit(cache=True, nogil=True, _nrt=False)
def network_torque(x_mean, x_scale, w1, b1, w2, b2, y_mean, y_scale, v_sign, x_lo, x_hi,
                   q, qd, tau, out):
    """Eq. 15 for one robot (numba): ``out`` (n,) <- ``tau_nn(q, qd, tau)``, N*m.
    Allocates nothing (``n <= dynamics.MAX_JOINTS``)."""
    n = q.shape[0]
    m = w1.shape[0]
    u = dyn.stack_array(1, 4 * n)[0]
    vs = v_sign[0]
    for i in range(n):
        qi = min(max(q[i], x_lo[i]), x_hi[i])
        vi = min(max(qd[i], x_lo[n + i]), x_hi[n + i])
        ti = min(max(tau[i], x_lo[2 * n + i]), x_hi[2 * n + i])
        u[i] = (qi - x_mean[i]) / x_scale[i]
        u[n + i] = (vi - x_mean[n + i]) / x_scale[n + i]
        u[2 * n + i] = (np.tanh(vi / vs) - x_mean[2 * n + i]) / x_scale[2 * n + i]
        u[3 * n + i] = (ti - x_mean[3 * n + i]) / x_scale[3 * n + i]
    for k in range(n):
        out[k] = b2[k]
    for j in range(m):
        a = b1[j]
        for i in range(4 * n):
            a += w1[j, i] * u[i]
        h = np.tanh(0.5 * a)  # = 2/(1+exp(-a)) - 1, Eq. 13
        for k in range(n):
            out[k] += w2[k, j] * h
    for k in range(n):
        out[k] = y_mean[k] + y_scale[k] * out[k]


def smooth_derivatives(y: np.ndarray, dt: float, window_s: float, polyorder: int = 3
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-causal Savitzky-Golay smoothing of measured positions (offline only).

    Parameters
    ----------
    y : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position, rad.
    dt : float
        Sample period, s.
    window_s : float
        Window length, s (rounded to an odd number of samples).
    polyorder : int
        Polynomial order.

    Returns
    -------
    q, qd, qdd : ndarray of shape (n_runs, n_steps, n_joints)
        rad, rad/s, rad/s^2.
    """
    from scipy.signal import savgol_filter

    win = max(polyorder + 2, int(round(window_s / dt)) | 1)
    q = savgol_filter(y, win, polyorder, deriv=0, axis=1)
    qd = savgol_filter(y, win, polyorder, deriv=1, delta=dt, axis=1)
    qdd = savgol_filter(y, win, polyorder, deriv=2, delta=dt, axis=1)
    return q, qd, qdd


#: With friction in the nominal model, the network trains on samples where every joint
#: slides at least this fast (rad/s): at rest the friction is the constraint torque,
#: and the model's Coulomb term, a sign of a noisy velocity, makes the target there
#: +-Coulomb noise that no network can fit (the identification's threshold).
SLIDING_RAD_S = 0.02


def training_set(nominal, y: np.ndarray, tau: np.ndarray, dt: float, *, window_s: float,
                 v_sign: float, skip_s: float, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (N, 4 n) and targets (N, n) for the torque network from fault-free runs.

    ``tau`` is smoothed by the Savitzky-Golay filter that gives ``q, qd, qdd``: the target
    ``M qdd + h - tau`` then holds no filter lag between its terms. A nominal model with
    friction keeps only samples where every joint slides (:data:`SLIDING_RAD_S`): the
    network learns what the model leaves where the model's friction law holds.
    """
    from scipy.signal import savgol_filter

    q, qd, qdd = smooth_derivatives(y, dt, window_s)
    win = max(5, int(round(window_s / dt)) | 1)  # the window of smooth_derivatives
    tau_s = savgol_filter(tau, win, 3, axis=1)
    n_runs, n_steps, n = y.shape
    edge = max(int(round(skip_s / dt)), int(round(window_s / dt)))
    sl = slice(edge, n_steps - int(round(window_s / dt)) // 2 - 1, stride)
    qs, vs, as_, ts = (np.ascontiguousarray(a[:, sl].reshape(-1, n)) for a in (q, qd, qdd, tau_s))
    if nominal.friction and np.any(nominal.coulomb_friction):
        from scipy.ndimage import maximum_filter1d
        # a rest smears over the filter window: drop that window's width around it
        rest = np.any(np.abs(qd) < SLIDING_RAD_S, axis=2).astype(np.uint8)
        rest = maximum_filter1d(rest, size=2 * win + 1, axis=1)
        keep = rest[:, sl].reshape(-1) == 0
        qs, vs, as_, ts = (np.ascontiguousarray(a[keep]) for a in (qs, vs, as_, ts))
    if qs.shape[0] < 10:
        raise bad("y", "runs long enough to train the network (>= 10 samples kept)", y.shape)
    idt = np.empty_like(qs)
    dyn.inverse_dynamics_batch(nominal.params, qs, vs, as_, idt)
    target = idt - ts
    return network_features(qs, vs, ts, v_sign), target


def train_torque_network(nominal, y: np.ndarray, tau: np.ndarray, dt: float, *, hidden: int = 32,
                         seed: int = 0, window_s: float = 0.05, v_sign: float = 0.01,
                         skip_s: float = 0.3, stride: int = 8, max_samples: int | None = None,
                         max_iter: int = 3000,
                         solver: str = "lbfgs", alpha: float = 1e-3, augment: int = 2,
                         jitter_q: float = 1e-3, jitter_qd: float = 0.02,
                         validation: float = 0.0) -> TorqueNetwork:
    """Train the torque network (Eq. 13-15) by backpropagation on fault-free runs.

    Parameters
    ----------
    nominal : RobotModel
        The nominal model the observers use (its inverse dynamics gives the target).
    y, tau : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position (rad) and the torque the observers read (N*m) of **fault-free**
        closed-loop runs (e.g. ``run_scenario`` with fault kind ``"none"``).
    dt : float
        Sample period, s.
    hidden : int
        Hidden neurons ``m`` (Eq. 15).
    seed : int
        Seed of the weight initialisation.
    window_s : float
        Savitzky-Golay window for the offline (non-causal) derivatives, s.
    v_sign : float
        Velocity scale of the sign feature, rad/s.
    skip_s : float
        Initial transient excluded from training, s.
    stride : int
        Sub-sampling of the training samples (neighbouring samples are nearly equal).
    max_samples : int, optional
        Raise the stride so that at most about this many samples remain (before
        augmentation). The fit's cost grows with the samples and its accuracy with the
        variety of motions it sees: over the reference family 256 runs thinned to 10,000
        samples (every 64th tick) left a lower residual than 64 runs at every 8th tick
        (21,000 samples) at a fifth of the training time (``docs/diagnosis.md``).
    max_iter : int
        Optimiser iterations. L-BFGS is far from converged after a few hundred: on the
        default scenario the fault-free NHVSO torque residual of joint 1 is 0.19 N*m rms
        after 400 iterations and 0.07-0.09 N*m after 3000 (sampled every 8th tick, as fast),
        against a 0.2 N*m actuator fault.
    solver : str
        scikit-learn solver (``"lbfgs"`` or ``"adam"``).
    alpha : float
        L2 penalty (weight decay). It bounds the network's slopes off the training
        trajectory, where the observers evaluate it: with 1e-4 and 3000 iterations the
        ANHVSO (whose fuzzy factor triples its gains) fell into a limit cycle with the
        network of some training seeds (fault-free torque residual 1.2-3.3 N*m rms instead
        of 0.1 on joints 1-3); 1e-3 removed it on the seeds checked.
    augment : int
        Copies of each sample with jittered inputs added to the training set (0: none).
        The network is evaluated at the observers' *estimates*, off the one-dimensional
        manifold the training trajectory traces in input space; jitter of the size of
        the estimation error during transients keeps its slope there bounded, which
        the observer loop needs for stability (without it some seeds diverge).
    jitter_q, jitter_qd : float
        Standard deviations of the input jitter, rad and rad/s.
    validation : float
        Share of the runs (the last ones, at least one) held out of the fit to decide,
        joint by joint, whether the network is used at all: a joint whose held-out
        target the network predicts no better than zero (mean square) gets
        ``tau_nn = 0`` (its output weights, bias and ``y_mean`` zero). Over an identified model the target is
        what identification leaves, mostly the noise of the offline derivatives, and a
        network fitted to it adds error instead of removing it. 0: every run is fitted
        and every joint used.

    Returns
    -------
    TorqueNetwork
    """
    from sklearn.neural_network import MLPRegressor

    y = np.asarray(y, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if y.ndim != 3 or y.shape != tau.shape:
        raise bad("y, tau", "arrays of equal shape (n_runs, n_steps, n_joints)",
                  (y.shape, tau.shape))
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(tau))):
        raise bad("y, tau", "finite values", "NaN or inf")
    validation = float(validation)
    if not 0.0 <= validation < 1.0:
        raise bad("validation", "a share in [0, 1)", validation)
    held = None
    if validation > 0.0:
        if y.shape[0] < 2:
            raise bad("y", "at least two runs (one is held out for validation)", y.shape)
        k = max(1, int(round(validation * y.shape[0])))
        held = (y[-k:], tau[-k:])
        y, tau = y[:-k], tau[:-k]
    if max_samples is not None:
        edge = max(int(round(skip_s / dt)), int(round(window_s / dt)))
        kept = y.shape[0] * max(1, y.shape[1] - edge - int(round(window_s / dt)) // 2 - 1)
        stride = max(stride, -(-kept // int(max_samples)))
    x, t = training_set(nominal, y, tau, dt, window_s=window_s, v_sign=v_sign, skip_s=skip_s,
                        stride=stride)
    n = y.shape[2]
    if augment > 0:
        rng = np.random.default_rng(seed)
        xs, ts = [x], [t]
        for _ in range(augment):
            qj = x[:, :n] + rng.normal(scale=jitter_q, size=x[:, :n].shape)
            vj = x[:, n:2 * n] + rng.normal(scale=jitter_qd, size=x[:, :n].shape)
            xs.append(network_features(qj, vj, x[:, 3 * n:], v_sign))
            ts.append(t)
        x = np.concatenate(xs)
        t = np.concatenate(ts)
    x_mean = x.mean(axis=0)
    x_scale = x.std(axis=0)
    x_scale[x_scale < 1e-9] = 1.0
    y_mean = t.mean(axis=0)
    y_scale = t.std(axis=0)
    y_scale[y_scale < 1e-9] = 1.0
    mlp = MLPRegressor(hidden_layer_sizes=(hidden,), activation="tanh", solver=solver,
                       alpha=alpha, max_iter=max_iter, random_state=seed, tol=1e-7)
    import warnings
    from sklearn.exceptions import ConvergenceWarning
    from threadpoolctl import threadpool_limits
    # One BLAS thread: the fit is a chain of small matrix products, which OpenBLAS's
    # spinning threads slow down many times on a loaded machine, and the weights would
    # otherwise depend on the thread count (summation order).
    with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
        warnings.simplefilter("ignore", ConvergenceWarning)
        mlp.fit((x - x_mean) / x_scale, (t - y_mean) / y_scale)
    a1, a2 = mlp.coefs_
    c1, c2 = mlp.intercepts_
    # tanh(a) = g(2 a): the bipolar sigmoid of Eq. 13 on doubled pre-activations
    qvt = np.concatenate([x[:, :2 * n], x[:, 3 * n:]], axis=1)  # (q, qd, tau) for clipping
    net = TorqueNetwork(x_mean, x_scale, 2.0 * a1.T, 2.0 * c1, a2.T, c2, y_mean, y_scale,
                        np.array([v_sign]), qvt.min(axis=0), qvt.max(axis=0))
    if held is None:
        return net
    return keep_predictive_joints(net, nominal, held[0], held[1], dt, window_s=window_s,
                                  skip_s=skip_s, stride=stride)


def keep_predictive_joints(net: TorqueNetwork, nominal, y: np.ndarray, tau: np.ndarray,
                           dt: float, *, window_s: float = 0.05, skip_s: float = 0.3,
                           stride: int = 8) -> TorqueNetwork:
    """``net`` with zero output on every joint where it predicts held-out runs no better
    than zero.

    The target is :func:`training_set`'s, ``M qdd + h - tau`` of ``nominal`` on runs the
    network was not fitted on (``y`` rad, ``tau`` N*m, shape (n_runs, n_steps, n)); a
    joint whose mean squared error with the network is not below the target's own mean
    square gets zero output weights, bias and offset (``tau_nn_j = 0``).
    """
    n = net.n_joints
    xv, tv = training_set(nominal, y, tau, dt, window_s=window_s,
                          v_sign=float(net.v_sign[0]), skip_s=skip_s, stride=stride)
    pred = net(xv[:, :n], xv[:, n:2 * n], xv[:, 3 * n:])
    useless = np.mean((tv - pred) ** 2, axis=0) >= np.mean(tv ** 2, axis=0)
    return replace(net, w2=np.where(useless[:, None], 0.0, net.w2),
                   b2=np.where(useless, 0.0, net.b2), y_mean=np.where(useless, 0.0, net.y_mean))

