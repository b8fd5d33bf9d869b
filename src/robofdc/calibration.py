"""A saved diagnosis model calibrated on a fault-free stretch of the robot it meets.

A model trained on one robot (robofdc's simulator, or one arm) meets another: other
masses, other friction, another controller. Its residuals' fault-free level then moves,
and an SVM whose boundary fits the training robot's fault-free spread calls the new
level a fault. ``robofdc diagnose --load-model M --input LOG --calibrate SECONDS`` (the
first ``SECONDS`` of each run of ``LOG`` declared fault-free) or ``--healthy LOG0``
(another, fault-free log of the same robot) re-estimates, on that stretch, what a
deployment must, and keeps the rest:

**Re-estimated**

1. **The nominal model**, by a few physical parameters, not all of them: a short stretch
   cannot identify the 14 n parameters of :mod:`robofdc.identify` (on 2 s of the PUMA
   560 a full fit reaches 0.02 N*m on the stretch and 0.4-0.7 N*m on joint 2 after it).
   The fit is regularised least squares on the identification's equations
   (:func:`robofdc.identify.solve.accumulate`: zero-phase filtered motion, sliding
   samples) in a subspace of the model's parameter vector ``theta_0``::

       theta = theta_0 + D a,   min_a  sum_i |Y_i theta - tau_i|^2 / sigma^2 + |a / s|^2

   with, per link ``j``, a scale ``(1 + a_j)`` of its ten inertial parameters (mass,
   first moment and inertia together: the same shape, another density; prior std
   ``link_scale_std``), and per joint a scale of its motor inertia, viscous and Coulomb
   friction (prior stds ``armature_scale_std``, ``viscous_scale_std``,
   ``coulomb_scale_std``). A joint's **friction** scales are fitted only when the stretch
   sees it slide both ways (``min_samples_per_direction`` sliding samples each): while a
   joint moves one way, its Coulomb torque is a constant that its gravity load can
   absorb just as well, and a wrong split shows as soon as it reverses.
2. **The torque network**: kept, joint by joint, only where it predicts the stretch's
   residual of the re-estimated model better than zero
   (:func:`robofdc.observers.network.keep_predictive_joints`, the rule of training).
3. **Each residual channel's fault-free level**: the observers on the calibrated model
   run over the stretch, and the median window energy of each of the ``2 n`` features
   is compared with the model's stored fault-free reference (``DiagnosisModel.reference``,
   the median over the training set's normal windows). The level follows the motion:
   on 16 fault-free runs of the robot the model was trained on, the median of a run's
   first 2 s lies within reference x [0.87, 1.19] for the position features and
   [0.68, 2.14] for the torque features (``bench/foreign_calibration.py --spread``). So
   a feature is corrected only when its ``ratio = reference / median`` lies outside
   ``[1/band, band]``, ``band`` = ``level_band_position`` (1.25) or
   ``level_band_torque`` (2.0): then ``E' = E * ratio`` (the stretch's level brought to
   the reference), else ``E' = E``; applied before the stored SVM (a shift of the log
   energies its scaler and boundary see).
   The spread is kept: a stretch of seconds holds a few independent windows, too few
   to estimate it.

**Kept**: the observers' gains, the window, hop and warm-up, the SVM, and the classical
thresholds (a model file holds none: the classical rules are scored in training only).

**Refused**, with one line naming the argument: a stretch shorter than
``min_s`` (or than warm-up + one window), a stretch whose re-estimated torque residual
steps by more than ``max_step_Nm`` (:func:`robofdc.identify.pipeline.residual_step`:
an actuator fault starting in it), a re-estimated model that is not physically consistent, and a stretch
whose own windows the calibrated model calls faulty in more than ``max_fault_share``
of them (a detected fault in it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from robofdc.errors import bad
from robofdc.params import check_bool, check_int, check_real, param, set_field

__all__ = ["CalibrationSettings", "Calibration", "calibrate", "stretch_energies",
           "window_energies"]


@dataclass(frozen=True)
class CalibrationSettings:
    """How a saved model is calibrated on a fault-free stretch (module docs)."""

    min_s: float = param(1.5, "s", "shortest calibration stretch per run (warm-up 0.8 s, "
                         "one 0.3 s window and 0.4 s of window starts at the defaults)")
    link_scale_std: float = param(0.1, "-", "prior std of each link's inertial scale "
                                  "(relative)")
    armature_scale_std: float = param(0.2, "-", "prior std of each motor inertia's scale")
    viscous_scale_std: float = param(0.5, "-", "prior std of each viscous friction's scale")
    coulomb_scale_std: float = param(0.3, "-", "prior std of each Coulomb friction's scale")
    residual_std_Nm: float = param(0.05, "N*m", "torque residual the fit does not chase "
                                   "(measurement noise and what the subspace cannot hold)")
    min_samples_per_direction: int = param(500, "-", "sliding samples each way before a "
                                           "joint's friction is re-estimated")
    fit_share: float = param(0.6, "-", "the re-estimate is first fitted on this first "
                             "part of each stretch and scored on the rest")
    min_heldout_gain: float = param(0.2, "-", "kept only if it lowers a joint's held-out "
                                    "torque residual rms (plus residual_std_Nm) by this "
                                    "share ...")
    max_heldout_loss: float = param(1.25, "-", "... and raises no joint's by more than "
                                    "this factor; otherwise the model's nominal is kept")
    max_step_Nm: float = param(0.2, "N*m", "largest step of the re-estimated torque "
                               "residual's mean in the stretch (identification refuses "
                               "0.1 on long runs; on 2 s a friction error the stretch "
                               "cannot refit steps it by up to 0.15 at a reversal)")
    level: bool = param(True, "-", "bring each feature's median stretch energy to the "
                        "model's reference (false: the nominal model and network only)")
    level_band_position: float = param(1.25, "-", "a position feature's level is "
                                       "corrected only when its stretch median lies "
                                       "outside reference x [1/band, band]")
    level_band_torque: float = param(2.0, "-", "the same for a torque feature (the median "
                                     "of 2 s of a robot the model fits spreads to 1.2 "
                                     "and 2.1: bench/foreign_calibration.py --spread)")
    max_fault_share: float = param(0.2, "-", "largest share of the stretch's windows the "
                                   "calibrated model may call faulty")

    def __post_init__(self) -> None:
        # name -> (low, low_open, high)
        bounds = {"min_s": (0.0, True, 1e6), "link_scale_std": (0.0, True, 1e6),
                  "armature_scale_std": (0.0, True, 1e6), "viscous_scale_std": (0.0, True, 1e6),
                  "coulomb_scale_std": (0.0, True, 1e6), "residual_std_Nm": (0.0, True, 1e6),
                  "max_step_Nm": (0.0, True, 1e6), "fit_share": (0.1, False, 0.9),
                  "min_heldout_gain": (0.0, False, 0.99), "max_heldout_loss": (1.0, False, 1e6),
                  "level_band_position": (1.0, False, 1e6),
                  "level_band_torque": (1.0, False, 1e6), "max_fault_share": (0.0, False, 1.0)}
        for name, (low, low_open, high) in bounds.items():
            set_field(self, name, check_real(name, getattr(self, name), low=low,
                                             low_open=low_open, high=high))
        set_field(self, "min_samples_per_direction", check_int(
            "min_samples_per_direction", self.min_samples_per_direction, low=1))
        set_field(self, "level", check_bool("level", self.level))


class Calibration(NamedTuple):
    """A calibrated model and what the calibration found.

    Attributes
    ----------
    model : robofdc.persist.DiagnosisModel
        The loaded model with the re-estimated nominal model, network and observers,
        and ``energy_scale`` (per observer, shape (2 n,)).
    report : dict
        JSON-ready: ``stretch_s`` (per stretch), ``link_scale`` (n,), per joint
        ``armature_scale``, ``viscous_scale``, ``coulomb_scale`` and
        ``friction_refitted`` (bool), ``torque_rms_before_Nm`` / ``torque_rms_after_Nm``
        over the stretch's sliding samples, ``network_joints_kept``, per observer
        ``energy_scale`` and ``fault_share`` (the stretch's windows called faulty).
    """

    model: Any
    report: dict


def _subspace(theta0: np.ndarray, n: int, refit_friction: np.ndarray,
              s: CalibrationSettings) -> tuple[np.ndarray, np.ndarray, list]:
    """Directions ``D`` (p, m), prior stds (m,), and what each direction is."""
    from robofdc.identify.regressor import N_JOINT, N_LINK
    p = theta0.size
    cols, stds, what = [], [], []
    for j in range(n):
        d = np.zeros(p)
        d[N_LINK * j:N_LINK * (j + 1)] = theta0[N_LINK * j:N_LINK * (j + 1)]
        cols.append(d), stds.append(s.link_scale_std), what.append(("link", j))
    base = N_LINK * n
    for i in range(n):
        k = base + N_JOINT * i
        # (armature), (viscous), (Coulomb and offset: the asymmetric pair scaled as one)
        groups = [("armature", (k,), s.armature_scale_std)]
        if refit_friction[i]:
            groups += [("viscous", (k + 1,), s.viscous_scale_std),
                       ("coulomb", (k + 2, k + 3), s.coulomb_scale_std)]
        for name, idx, std in groups:
            d = np.zeros(p)
            d[list(idx)] = theta0[list(idx)]
            if np.any(d):
                cols.append(d), stds.append(std), what.append((name, i))
    return np.stack(cols, axis=1), np.asarray(stds), what


def _refit_nominal(nominal, stretches, dt: float, s: CalibrationSettings):
    from robofdc.identify import IdentifySettings
    from robofdc.identify.pipeline import residual_step, residuals
    from robofdc.identify.regressor import is_consistent, model_from_vector, prior_vector
    from robofdc.identify.signals import filtered_motion, sliding_mask
    from robofdc.identify.solve import accumulate
    ident = IdentifySettings()
    n = nominal.n_joints
    motions = [filtered_motion(y, tau, dt, ident) for y, tau in stretches]
    masks = [sliding_mask(m.qd, dt, ident) for m in motions]
    up = sum(np.sum(k & (m.qd > 0), axis=0) for m, k in zip(motions, masks))
    down = sum(np.sum(k & (m.qd < 0), axis=0) for m, k in zip(motions, masks))
    refit = np.minimum(up, down) >= s.min_samples_per_direction
    theta0 = prior_vector(nominal)
    D, std, what = _subspace(theta0, n, refit, s)

    def solve(ms):
        eq = accumulate(nominal.pin_model, motions, ms)
        ext = np.append(theta0, -1.0)
        p = theta0.size
        # each joint's reduced equations R_i [theta; -1]; the prior in units of the
        # residual level
        lhs = np.vstack([eq.r[i][:, :p] @ D for i in range(n)]
                        + [np.diag(s.residual_std_Nm / std)])
        rhs = np.concatenate([-(eq.r[i] @ ext) for i in range(n)] + [np.zeros(std.size)])
        return np.linalg.lstsq(lhs, rhs, rcond=None)[0]

    def rms(th, ms):
        sq = sum(np.sum(residuals(nominal.pin_model, th, m) ** 2 * k, axis=0)
                 for m, k in zip(motions, ms))
        return np.sqrt(sq / np.maximum(sum(k.sum(axis=0) for k in ms), 1))

    # out of sample first: fitted on each stretch's first part, scored on its last
    cut = [int(round(s.fit_share * m.q.shape[0])) for m in motions]
    early = [k & (np.arange(k.shape[0]) < c)[:, None] for k, c in zip(masks, cut)]
    late = [k & ~e for k, e in zip(masks, early)]
    held_prior = rms(theta0, late)
    held_refit = rms(theta0 + D @ solve(early), late)
    # differences below the residual level do not count; joints the held-out part
    # does not see sliding count as unchanged
    seen = sum(k.sum(axis=0) for k in late) > 0
    ratio = np.where(seen, (held_refit + s.residual_std_Nm) / (held_prior + s.residual_std_Nm),
                     1.0)
    accept = bool(ratio.min() <= 1 - s.min_heldout_gain and ratio.max() <= s.max_heldout_loss)
    a = solve(masks) if accept else np.zeros(std.size)
    theta = theta0 + D @ a
    ok, why = is_consistent(theta, n)
    if not ok:
        raise bad("--calibrate", "a stretch giving a physically consistent model (one "
                  "that excites what differs: a longer --healthy log)", why)
    before, after = rms(theta0, masks), rms(theta, masks)
    for m, k in zip(motions, masks):
        step = residual_step(residuals(nominal.pin_model, theta, m), k)
        if step.max() > s.max_step_Nm:
            j = int(step.argmax())
            raise bad("--calibrate", f"a fault-free stretch (torque residual steps <= "
                      f"{s.max_step_Nm:g} N*m)", f"joint {j + 1} residual steps by "
                      f"{step[j]:.3g} N*m (a fault starting in the stretch, or a robot "
                      "it cannot refit: a longer --healthy log)")
    scales = {name: np.zeros(n) for name in ("link", "armature", "viscous", "coulomb")}
    for (name, j), aj in zip(what, a):
        scales[name][j] = aj
    model = model_from_vector(nominal, theta, name=nominal.name)
    report = {"nominal_refitted": accept,
              "heldout_rms_prior_Nm": held_prior.tolist(),
              "heldout_rms_refit_Nm": held_refit.tolist(),
              "link_scale": (1 + scales["link"]).tolist(),
              "armature_scale": (1 + scales["armature"]).tolist(),
              "viscous_scale": (1 + scales["viscous"]).tolist(),
              "coulomb_scale": (1 + scales["coulomb"]).tolist(),
              "friction_refitted": refit.tolist(),
              "sliding_samples_up": np.asarray(up).tolist(),
              "sliding_samples_down": np.asarray(down).tolist(),
              "torque_rms_before_Nm": before.tolist(),
              "torque_rms_after_Nm": after.tolist()}
    return model, report


def window_energies(model, observer, y: np.ndarray, tau: np.ndarray, where: str = "run"
                    ) -> tuple[np.ndarray, np.ndarray]:
    """A model's windows of one recording and their energies.

    The observer runs over the whole recording from its first sample; windows of
    ``model.window`` ticks start every ``model.hop`` ticks from ``model.warmup``, as in
    training. Energies are as computed (no ``energy_scale``).

    Parameters
    ----------
    model : robofdc.persist.DiagnosisModel
    observer : Observer
        One of the model's observers (or a calibrated one).
    y, tau : ndarray of shape (n_steps, n)
        Measured positions (rad) and torques (N*m).
    where : str
        Names the recording in errors.

    Returns
    -------
    starts : ndarray of int, shape (n_windows,)
        First tick of each window.
    E : ndarray of shape (n_windows, 2 n)
        Residual energies (rad^2, then (N*m)^2).

    Raises
    ------
    robofdc.errors.ConfigError
        For residuals or energies that are not finite (the observer diverged).
    """
    from robofdc.features import energy_at, residual_channels, window_starts
    from robofdc.sim import run_observer
    starts = window_starts(y.shape[0], model.window, model.hop, first=model.warmup)
    out = run_observer(observer, y[None], tau[None], model.dt)
    ch = residual_channels(out.position_residual, out.torque_residual)
    if not np.all(np.isfinite(ch)):
        raise bad("--input", "a log the observer can follow",
                  f"{where}: non-finite residuals (the observer diverged)")
    E = energy_at(ch, np.zeros(starts.size, dtype=np.int64), starts, model.window)
    if not np.all(np.isfinite(E)):
        raise bad("--input", "finite residual energies", f"{where}: overflow")
    return starts, E


def stretch_energies(model, name: str, stretches, observer=None) -> np.ndarray:
    """Window energies of one observer over the stretches, shape (n_windows, 2 n)
    (:func:`window_energies` of each, concatenated)."""
    obs = observer if observer is not None else model.observers[name]
    return np.concatenate([window_energies(model, obs, y, tau, f"stretch {k}")[1]
                           for k, (y, tau) in enumerate(stretches)])


def calibrate(model, stretches: Sequence[tuple[np.ndarray, np.ndarray]],
              settings: CalibrationSettings | None = None, *,
              observers: Sequence[str] | None = None) -> Calibration:
    """Calibrate a loaded model on fault-free stretches of the robot it meets.

    Parameters
    ----------
    model : robofdc.persist.DiagnosisModel
    stretches : sequence of (y, tau)
        Measured positions (rad) and torques (N*m), each of shape (n_steps, n), sampled
        at the model's rate; the robot is declared fault-free on all of them.
    settings : CalibrationSettings, optional
    observers : sequence of str, optional
        Observers to calibrate the level of (default: every observer of the model).

    Returns
    -------
    Calibration

    Raises
    ------
    robofdc.errors.ConfigError
        One line: a stretch too short, a fault in it, an inconsistent re-estimate.
    """
    from robofdc.observers import observer_bank
    from robofdc.observers.network import keep_predictive_joints
    s = settings or CalibrationSettings()
    need = max(s.min_s, (model.warmup + model.window) * model.dt)
    lengths = [y.shape[0] * model.dt for y, _ in stretches]
    if not stretches or min(lengths) < need - 1e-9:
        raise bad("--calibrate", f"a fault-free stretch of at least {need:g} s per run",
                  f"{min(lengths, default=0.0):g} s")
    names = list(observers) if observers else list(model.classifiers)
    first = next(iter(model.observers.values()))
    nominal, report = _refit_nominal(first.nominal, stretches, model.dt, s)
    network = model.network
    if network is not None:
        longest = max(range(len(stretches)), key=lambda k: lengths[k])
        y, tau = stretches[longest]
        network = keep_predictive_joints(network, nominal, y[None], tau[None], model.dt)
        report["network_joints_kept"] = (np.any(network.w2 != 0, axis=1)
                                         | (network.b2 != 0)).tolist()
    bank = observer_bank(nominal, network, first.gains)
    new_obs = {n: bank[n] for n in model.observers}
    scale = {}
    report["energy_scale"], report["fault_share"] = {}, {}
    for name in names:
        E = stretch_energies(model, name, stretches, new_obs[name])
        med = np.maximum(np.median(E, axis=0), 1e-300)
        # a level within the band is what a stretch's few windows give anyway (the
        # level follows the motion); beyond it, the robot's level differs: corrected
        ratio = np.asarray(model.reference[name]) / med if s.level else np.ones_like(med)
        nj = ratio.size // 2
        band = np.repeat([s.level_band_position, s.level_band_torque], nj)
        scale[name] = np.where(np.abs(np.log(ratio)) > np.log(band), ratio, 1.0)
        cls = np.asarray(model.classifiers[name].predict(E * scale[name]))
        share = float(np.mean(cls != 0))
        report["energy_scale"][name] = scale[name].tolist()
        report["fault_share"][name] = share
        if share > s.max_fault_share:
            raise bad("--calibrate", f"a fault-free stretch (at most "
                      f"{100 * s.max_fault_share:g} % of its windows called faulty)",
                      f"{name}: {100 * share:.1f} % (a fault in the stretch?)")
    report["stretch_s"] = lengths
    calibrated = replace(model, observers=new_obs, network=network,
                         energy_scale={**(model.energy_scale or {}), **scale})
    return Calibration(calibrated, report)
