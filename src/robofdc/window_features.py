"""Window features beyond the paper's energies, and rest detection from the measurement.

The paper's feature of a window is the energy of each residual channel (Eq. 23,
:mod:`robofdc.features`). This module adds, per window ``[s, s + W)`` and joint ``j``,
blocks that a ``[diagnosis] feature_sets`` entry such as ``"energy+level+rest"`` joins
to it (each one scored as its own Table 3 column, ``<OBSERVER>+level+rest``):

``level``
    ``L_j = (mean_k r_tau[k, j])^2``, (N*m)^2: the square of the torque residual's
    window mean. The energy ``E = W (mean^2 + variance)`` mixes a persistent level (a
    fault) with noise; the mean keeps the level and averages the noise down by ``W``.
    The sign is dropped: fault signs are drawn at random, so a class is symmetric in it,
    and the square keeps the SVM's ``log10`` scaling.
``contrast``
    The ``2 n`` energies of the preceding window ``[s - W, s)``: an onset is a rise
    against what came before, which the window's own energy cannot tell from a window
    of a motion that is noisy throughout. (Its ratio to the window's energy is a
    difference of logs, which the SVM's ``log10`` scaling gives it.)
``rest``
    ``R_j = (ticks at which joint j is judged at rest + 1) / W``: the share of the window
    the joint rests, from the measured position alone (:func:`rest_flags`), never
    from the plant's truth. While a joint rests its friction is whatever holds it, so
    its torque residual is unknown within +-breakaway; the share tells the classifier
    how far the window's torque channels can be trusted. The ``+ 1`` keeps the
    ``log10`` finite; ``R_j`` lies in ``[1 / W, 1 + 1 / W]``.
``momentum``
    The classical window statistics (persistent momentum residual ``T_j``, N*m, and
    position step ``S_j``, rad; :mod:`robofdc.diagnosis.classical`).

Every block is non-negative, so the SVM's ``log10`` then standardisation applies to all
columns alike.
"""

from __future__ import annotations

import numpy as np

from robofdc.errors import bad
from robofdc.features import energy_at, feature_names, window_sum_at

#: Feature blocks a ``[diagnosis] feature_sets`` entry may join, in column order.
BLOCKS: tuple[str, ...] = ("energy", "level", "contrast", "rest", "momentum")
#: Half-width of the central difference of :func:`rest_flags`, s.
REST_HALF_WINDOW_S = 0.005


def parse_feature_set(name: str, text: str) -> tuple[str, ...]:
    """Blocks of one feature set: ``"energy"`` or ``"energy+<block>+..."``.

    Returns the blocks in :data:`BLOCKS` order; the set must start with ``energy``
    (the paper's features are always kept) and name each block once.
    """
    if not isinstance(text, str):
        raise bad(name, f"a string of blocks joined by '+' ({', '.join(BLOCKS)})", text)
    parts = [p.strip() for p in text.split("+")]
    if not parts or parts[0] != "energy" or len(set(parts)) != len(parts) or any(
            p not in BLOCKS for p in parts):
        raise bad(name, "'energy' followed by distinct blocks joined by '+' "
                  f"(from {', '.join(BLOCKS[1:])})", text)
    return tuple(b for b in BLOCKS if b in parts)


def feature_set_label(blocks: tuple[str, ...]) -> str:
    """Column suffix of a feature set: ``""`` for the paper's energies, else
    ``"+level+rest"`` and so on."""
    return "".join(f"+{b}" for b in blocks if b != "energy")


def block_names(block: str, n_joints: int) -> tuple[str, ...]:
    """Column names of one block for ``n_joints`` joints (the energy block's are
    :func:`robofdc.features.feature_names`)."""
    if block == "energy":
        return feature_names(n_joints)
    j = range(1, n_joints + 1)
    return {"level": tuple(f"L_tau{i}" for i in j),
            "contrast": tuple([f"Eprev_pos{i}" for i in j] + [f"Eprev_tau{i}" for i in j]),
            "rest": tuple(f"R{i}" for i in j),
            "momentum": tuple([f"T{i}" for i in j] + [f"S{i}" for i in j])}[block]


def rest_flags(y: np.ndarray, dt: float, speed_rad_s: float,
               half_window_s: float = REST_HALF_WINDOW_S) -> np.ndarray:
    """Ticks at which a joint is judged at rest, from the measured position alone.

    The velocity is the central difference ``(y[k + h] - y[k - h]) / (2 h dt)`` over
    ``h = half_window_s / dt`` ticks (one-sided at the ends of a run); a joint rests
    where its magnitude is below ``speed_rad_s``. With the default scenario's encoder
    noise (0.001 deg std) the difference's noise is 2.5e-3 rad/s std at ``h = 5``, so
    the default 0.02 rad/s (:data:`robofdc.observers.network.SLIDING_RAD_S`, the speed
    below which the network and the identification do not trust a sample) lies 8 std
    above it. The flag looks ``h`` ticks ahead: a window's rest share is known ``h``
    ticks after the window ends.

    Parameters
    ----------
    y : ndarray of shape (n_runs, n_steps, n_joints)
        Measured position, rad.
    dt : float
        Tick period, s.
    speed_rad_s : float
        Rest threshold, rad/s.
    half_window_s : float
        Half-width of the central difference, s.

    Returns
    -------
    ndarray of shape (n_runs, n_steps, n_joints), bool
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 3:
        raise bad("y", "an array of shape (n_runs, n_steps, n_joints)", y.shape)
    n_steps = y.shape[1]
    h = max(1, int(round(half_window_s / dt)))
    k = np.arange(n_steps)
    hi, lo = np.minimum(k + h, n_steps - 1), np.maximum(k - h, 0)
    span = np.maximum(hi - lo, 1) * dt
    v = (y[:, hi] - y[:, lo]) / span[None, :, None]
    return np.abs(v) < speed_rad_s


def window_blocks(blocks: tuple[str, ...], channels: np.ndarray, rest: np.ndarray | None,
                  run: np.ndarray, start: np.ndarray, window: int,
                  momentum: np.ndarray | None = None) -> np.ndarray:
    """The feature columns of selected windows for a feature set, float32.

    Parameters
    ----------
    blocks : tuple of str
        From :func:`parse_feature_set`.
    channels : ndarray of shape (n_runs, n_steps, 2 n_joints)
        Residual channels (:func:`robofdc.features.residual_channels`): rad, then N*m.
    rest : ndarray of shape (n_runs, n_steps, n_joints), bool, optional
        :func:`rest_flags` (needed for the ``rest`` block).
    run, start : ndarray of shape (n_samples,), int
        Run (index into ``channels``) and first tick of each window; for ``contrast``
        every start must be at least ``window``.
    window : int
        Window length, ticks.
    momentum : ndarray of shape (n_samples, 2 n_joints), optional
        The classical statistics of the same windows (needed for ``momentum``).

    Returns
    -------
    ndarray of shape (n_samples, n_columns), float32
        The blocks' columns in order (:func:`block_names`).
    """
    n = channels.shape[2] // 2
    cols = []
    for b in blocks:
        if b == "energy":
            cols.append(energy_at(channels, run, start, window))
        elif b == "level":
            cols.append(np.square(window_sum_at(channels[:, :, n:], run, start, window)
                                  / window))
        elif b == "contrast":
            if run.size and int(np.min(start)) < window:
                raise bad("warmup_s", "at least one window (the contrast block needs the "
                          "window before each sample)", f"a window starting at tick "
                          f"{int(np.min(start))} < {window}")
            cols.append(energy_at(channels, run, start - window, window))
        elif b == "rest":
            cols.append((window_sum_at(rest, run, start, window) + 1.0) / window)
        else:  # momentum
            cols.append(np.asarray(momentum, dtype=float))
    return np.concatenate(cols, axis=1).astype(np.float32)
