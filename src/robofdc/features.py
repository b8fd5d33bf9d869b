"""Residual-energy features (paper Eq. 23) as a scikit-learn transformer.

The energy of a residual ``r`` over a window of ``W`` ticks starting at tick ``s`` is
``E = sum_{k=s}^{s+W-1} r_k^2`` (paper Eq. 23, with ``M = W``). One *sample* of the
diagnosis data set is the vector of energies of the ``2 n`` residual channels of one
window (12 for the PUMA 560): the position residual (rad, Eq. 22) of joints 1..n, then
the torque residual (N*m, Eq. 2-6) of joints 1..n, so position energies are in rad^2
and torque energies in (N*m)^2.

Windows are counted in **ticks** (control periods) here; the configuration edge
(:class:`robofdc.diagnosis.DiagnosisSettings`) states them in seconds and
converts once. Energies come from one cumulative sum per channel, so all windows of
all runs cost two gathers, not a Python loop over windows.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from robofdc.errors import bad
from robofdc.params import check_int



def feature_names(n_joints: int) -> tuple[str, ...]:
    """Feature names in column order for ``n_joints`` joints: ``E_pos1..n``, ``E_tau1..n``."""
    return tuple([f"E_pos{j}" for j in range(1, n_joints + 1)]
                 + [f"E_tau{j}" for j in range(1, n_joints + 1)])


def feature_units(n_joints: int) -> tuple[str, ...]:
    """Units of the features, in column order."""
    return ("rad^2",) * n_joints + ("(N*m)^2",) * n_joints


#: Feature names of the PUMA 560 (6 joints), in column order.
FEATURE_NAMES: tuple[str, ...] = feature_names(6)
#: Units of the PUMA 560's features, in column order.
FEATURE_UNITS: tuple[str, ...] = feature_units(6)


def residual_channels(position_residual: np.ndarray, torque_residual: np.ndarray) -> np.ndarray:
    """Stack the residuals of an observer into the ``2 n`` feature channels.

    Parameters
    ----------
    position_residual : ndarray of shape (n_runs, n_steps, n_joints)
        ``y - y_hat``, rad.
    torque_residual : ndarray of shape (n_runs, n_steps, n_joints)
        Torque residual, N*m.

    Returns
    -------
    ndarray of shape (n_runs, n_steps, 2 * n_joints)
        Position channels first, then torque channels.
    """
    return np.concatenate([np.asarray(position_residual, dtype=float),
                           np.asarray(torque_residual, dtype=float)], axis=-1)


def window_starts(n_steps: int, window: int, hop: int, first: int = 0) -> np.ndarray:
    """Start ticks of every whole window ``[s, s + window)`` inside ``[first, n_steps)``.

    Returns
    -------
    ndarray of shape (n_windows,), int64
    """
    if window > n_steps - first:
        raise bad("window", f"at most the {n_steps - first} ticks of a run", window)
    return np.arange(first, n_steps - window + 1, hop, dtype=np.int64)


def energy_at(residuals: np.ndarray, run: np.ndarray, start: np.ndarray, window: int
              ) -> np.ndarray:
    """Energies of selected windows, by cumulative sums (no loop over windows).

    Parameters
    ----------
    residuals : ndarray of shape (n_runs, n_steps, n_channels)
        Residual channels (see :func:`residual_channels`).
    run : ndarray of shape (n_samples,), int
        Run index of each window.
    start : ndarray of shape (n_samples,), int
        First tick of each window.
    window : int
        Window length, ticks.

    Returns
    -------
    ndarray of shape (n_samples, n_channels)
        ``sum_{k=start}^{start+window-1} r[run, k]^2`` per channel.
    """
    r = np.asarray(residuals, dtype=float)
    n_runs, n_steps, n_ch = r.shape
    run = np.asarray(run, dtype=np.int64)
    start = np.asarray(start, dtype=np.int64)
    if run.size and (start.min() < 0 or start.max() + window > n_steps):
        raise bad("window", f"windows inside the {n_steps} ticks of a run",
                  f"start {start.min()}..{start.max()} with length {window}")
    e = window_sum_at(np.square(r), run, start, window)
    return np.maximum(e, 0.0, out=e)  # rounding can give -1e-30 where r == 0


def window_sum_at(values: np.ndarray, run: np.ndarray, start: np.ndarray, window: int
                  ) -> np.ndarray:
    """Sums ``sum_{k=start}^{start+window-1} values[run, k]`` of selected windows.

    Parameters
    ----------
    values : ndarray of shape (n_runs, n_steps, n_channels)
    run, start : ndarray of shape (n_samples,), int
        Run index and first tick of each window (inside the run: not checked here).
    window : int
        Window length, ticks.

    Returns
    -------
    ndarray of shape (n_samples, n_channels)
    """
    v = np.asarray(values, dtype=float)
    n_runs, n_steps, n_ch = v.shape
    # Cumulative sum with a leading zero: S = c[s + W] - c[s]. Subtracting two float64
    # partial sums loses at most ~1e-16 of the run's total, far below one window's
    # measurement-noise energy.
    c = np.zeros((n_runs, n_steps + 1, n_ch))
    np.cumsum(v, axis=1, out=c[:, 1:])
    run = np.asarray(run, dtype=np.int64)
    start = np.asarray(start, dtype=np.int64)
    return c[run, start + window] - c[run, start]


class ResidualEnergy(TransformerMixin, BaseEstimator):
    """Windowed residual energy (paper Eq. 23) of every channel.

    A stateless transformer from residual time series to one feature vector per
    window. It changes the number of samples (runs -> windows), so it sits in front
    of the classifier :class:`~sklearn.pipeline.Pipeline`, not inside it.

    Parameters
    ----------
    window : int
        Window length, ticks (control periods).
    hop : int
        Distance between the starts of consecutive windows, ticks.

    Attributes
    ----------
    n_features_in_ : int
        Number of residual channels seen in :meth:`fit`.
    """

    def __init__(self, window: int = 100, hop: int = 1) -> None:
        self.window = window
        self.hop = hop

    def _check(self) -> None:
        check_int("window", self.window, low=1)
        check_int("hop", self.hop, low=1)

    def fit(self, X: np.ndarray, y=None) -> "ResidualEnergy":
        """Check parameters and the input shape.

        Parameters
        ----------
        X : ndarray of shape (n_runs, n_steps, n_channels)
            Residual channels.
        """
        self._check()
        X = np.asarray(X)
        if X.ndim != 3:
            raise bad("X", "an array of shape (n_runs, n_steps, n_channels)", X.shape)
        window_starts(X.shape[1], self.window, self.hop)
        self.n_features_in_ = X.shape[2]
        return self

    def window_starts(self, n_steps: int) -> np.ndarray:
        """Start tick of each window of a run of ``n_steps`` ticks, shape (n_windows,)."""
        self._check()
        return window_starts(n_steps, self.window, self.hop)

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Energy of every window of every run.

        Parameters
        ----------
        X : ndarray of shape (n_runs, n_steps, n_channels)
            Residual channels (rad for position, N*m for torque).

        Returns
        -------
        ndarray of shape (n_runs * n_windows, n_channels)
            Run-major: rows ``i * n_windows .. (i + 1) * n_windows - 1`` are run ``i``'s
            windows in time order.
        """
        check_is_fitted(self, "n_features_in_")
        X = np.asarray(X, dtype=float)
        if X.ndim != 3 or X.shape[2] != self.n_features_in_:
            raise bad("X", f"shape (n_runs, n_steps, {self.n_features_in_})", X.shape)
        starts = self.window_starts(X.shape[1])
        n_runs = X.shape[0]
        run = np.repeat(np.arange(n_runs), starts.size)
        return energy_at(X, run, np.tile(starts, n_runs), self.window)

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """Names of the output columns (scikit-learn API).

        Parameters
        ----------
        input_features : sequence of str, optional
            Channel names; the outputs are then ``E_<name>``.

        Returns
        -------
        ndarray of shape (n_channels,), object
            :func:`feature_names` for ``2 n`` channels (positions, then torques), else
            ``E0, E1, ...``.
        """
        check_is_fitted(self, "n_features_in_")
        if input_features is not None:
            return np.asarray([f"E_{f}" for f in input_features], dtype=object)
        if self.n_features_in_ % 2 == 0:
            return np.asarray(feature_names(self.n_features_in_ // 2), dtype=object)
        return np.asarray([f"E{i}" for i in range(self.n_features_in_)], dtype=object)
