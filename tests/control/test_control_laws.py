"""Control laws: the compiled kernels against hand-computed terms, batch == loop,
real-time path == simulator, fuzzy and observer inputs used as documented."""

import numpy as np
import pytest

from robofdc import dynamics as dyn
from robofdc.control.amfbvsc import AMFBVSC
from robofdc.control.bvsc import BVSC, RealTimeLoop, adaptive_fuzzy, lowpass_alpha
from robofdc.control.fbvsc import FBVSC
from robofdc.control.gains import AdaptiveGains, ObserverFeedbackGains
from robofdc.control.mfbvsc import MFBVSC
from robofdc.control.registry import CONTROLLERS, make_controller, parse_controllers
from robofdc.control.vsc import VSC
from robofdc.errors import ConfigError
from robofdc.scenario import build_models
from robofdc.faults import FaultBatch, FaultSpec
from robofdc.fuzzy import evaluate, table2_pd
from robofdc.scenario import Scenario
from robofdc.sim import ObserverOutput, simulate
from robofdc.trajectory import Reference

DT = 1e-3


@pytest.fixture(scope="module")
def models():
    return build_models(Scenario())


def _ref(q, n=6):
    return Reference(np.asarray(q, float), np.zeros(n), np.zeros(n))


def _est(n_runs, fault=0.0, vel=0.0, model_torque=0.0):
    z = np.zeros((n_runs, 6))
    return ObserverOutput(z, z + vel, z + fault, z, z, z + model_torque)


def test_registry_names_and_parse():
    assert list(CONTROLLERS) == ["VSC", "BVSC", "FBVSC", "MFBVSC", "AMFBVSC"]
    assert parse_controllers("AMFBVSC,BVSC") == ("AMFBVSC", "BVSC")
    for bad in ("PID", "BVSC,BVSC", "", "VSC,"):
        with pytest.raises(ConfigError, match="--controllers"):
            parse_controllers(bad)


def test_bvsc_first_step_is_nominal_computed_torque(models):
    # at rest on the reference every surface is zero, so tau = g_nom(q) (+ nothing)
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    ctl = BVSC(nom)
    st = ctl.init(q, _ref(q[0]), DT)
    st, tau = ctl.step(st, q, _ref(q[0]), None, DT)
    g = np.empty(6)
    dyn.gravity_torque(nom.params, q[0], g)
    np.testing.assert_allclose(tau[0], g, rtol=0, atol=1e-10)  # same RNEA, rounding only


def test_fbvsc_adds_table2_output_and_its_integral(models):
    _, nom = models
    q_ref = np.array([0.1, 0.7, -3.0, 0.2, 0.5, 0.1])
    e = np.array([0.01, -0.02, 0.005, 0.0, -0.001, 0.03])
    y = (q_ref + e)[None]
    b, f = BVSC(nom), FBVSC(nom)
    _, tb = b.step(b.init(y, _ref(q_ref), DT), y, _ref(q_ref), None, DT)
    _, tf = f.step(f.init(y, _ref(q_ref), DT), y, _ref(q_ref), None, DT)
    fg = f.fuzzy
    # e_dot = 0: velocity filter starts at qd_ref = 0 and y has not moved
    upd = fg.u_gain * evaluate(table2_pd(n_points=fg.n_points), fg.e_gain * e, 0.0)
    np.testing.assert_allclose(tf[0] - tb[0], upd * (1.0 + DT * fg.pi_gain_per_s),
                               rtol=0, atol=1e-9)
    assert np.all(np.sign(upd[e != 0]) == -np.sign(e[e != 0]))  # pushes back to the reference


def test_vsc_compensates_filtered_fault_estimate(models):
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    c = VSC(nom)
    _, t0 = c.step(c.init(q, _ref(q[0]), DT), q, _ref(q[0]), None, DT)
    _, t1 = c.step(c.init(q, _ref(q[0]), DT), q, _ref(q[0]), _est(1, fault=2.0), DT)
    np.testing.assert_allclose(t0 - t1, 2.0 * lowpass_alpha(c.fault_cutoff_hz, DT), atol=1e-12)


def test_mfbvsc_requires_observer_and_uses_its_fault(models):
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    c = MFBVSC(nom, observer=ObserverFeedbackGains(compensate_fault=True, fault_highpass_hz=0.0))
    st = c.init(q, _ref(q[0]), DT)
    with pytest.raises(ConfigError, match="MFBVSC feedback"):
        c.step(st, q, _ref(q[0]), None, DT)
    _, t0 = c.step(st, q, _ref(q[0]), _est(1), DT)
    _, t1 = c.step(st, q, _ref(q[0]), _est(1, fault=1.0), DT)
    np.testing.assert_allclose(t0 - t1, lowpass_alpha(50.0, DT), atol=1e-12)


def test_sensor_offset_jump_is_estimated_and_removed(models):
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    b = np.deg2rad(0.015)
    c = AMFBVSC(nom)
    st = c.init(q, _ref(q[0]), DT)
    st, _ = c.step(st, q, _ref(q[0]), _est(1), DT)
    s_ok, t_ok = c.step(st, q, _ref(q[0]), _est(1), DT)
    y = q.copy()
    y[0, 1] += b
    s_j, t_j = c.step(st, y, _ref(q[0]), _est(1), DT)
    np.testing.assert_allclose(s_j.offset[0], [0, b, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(t_j, t_ok, atol=1e-9)
    # noise-sized steps are not offsets
    y = q + 3e-5
    s_n, _ = c.step(st, y, _ref(q[0]), _est(1), DT)
    assert np.all(s_n.offset == 0.0)


def test_compensation_adds_the_observer_network(models):
    # Theta_hat is what nominal model + network leave unexplained: the compensated
    # disturbance is Theta_hat + tau_nn, the network torque the observer's step used
    from robofdc.observers import TorqueNetwork
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    z = TorqueNetwork.zeros(6)
    net = TorqueNetwork(*z.arrays()[:6], np.full(6, 2.0), *z.arrays()[7:])  # tau_nn = 2 N*m
    og = ObserverFeedbackGains(compensate_fault=True, fault_highpass_hz=0.0)
    plain, with_net = MFBVSC(nom, observer=og), MFBVSC(nom, observer=og, network=net)
    # the observer's step used 0.7 N*m (its estimates, not this q): a controller that
    # re-evaluated the network here would add its 2 N*m instead
    est = _est(1, fault=1.0, model_torque=0.7)
    _, t0 = plain.step(plain.init(q, _ref(q[0]), DT), q, _ref(q[0]), est, DT)
    _, t1 = with_net.step(with_net.init(q, _ref(q[0]), DT), q, _ref(q[0]), est, DT)
    np.testing.assert_allclose(t0 - t1, 0.7 * lowpass_alpha(50.0, DT), atol=1e-12)
    with pytest.raises(ConfigError, match="real-time"):
        RealTimeLoop(with_net, None, DT, q[0], np.zeros(6))


def test_fault_compensation_frozen_after_a_sensor_jump(models):
    # the observer's re-convergence onto a shifted measurement is no torque: after a
    # detected jump the compensation keeps its value for jump_hold_s, then follows again
    _, nom = models
    q = np.array([[0.1, 0.7, -3.0, 0.2, 0.5, 0.1]])
    og = ObserverFeedbackGains(compensate_fault=True, fault_highpass_hz=0.0, jump_hold_s=0.003)
    c = MFBVSC(nom, observer=og)
    st = c.init(q, _ref(q[0]), DT)
    st, _ = c.step(st, q, _ref(q[0]), _est(1, fault=1.0), DT)
    y = q.copy()
    y[0, 1] += np.deg2rad(0.015)
    st_j, _ = c.step(st, y, _ref(q[0]), _est(1, fault=5.0), DT)
    np.testing.assert_array_equal(st_j.theta_f, st.theta_f)
    assert np.all(st_j.hold == 2.0)
    for _ in range(2):
        st_j, _ = c.step(st_j, y, _ref(q[0]), _est(1, fault=5.0), DT)
    np.testing.assert_array_equal(st_j.theta_f, st.theta_f)
    st_j, _ = c.step(st_j, y, _ref(q[0]), _est(1, fault=5.0), DT)
    assert np.all(st_j.theta_f > st.theta_f)


def _df_centroids(g):
    """Centroids of the four output sets Z, S, M, B of the d_f system (triangles with
    peaks at d_min + k (d_max - d_min) / 3, half triangles at the ends)."""
    lo, w = g.d_min, (g.d_max - g.d_min) / 3.0
    return np.array([lo + w / 3.0, lo + w, lo + 2.0 * w, g.d_max - w / 3.0])


def test_adaptive_factor_at_the_set_peaks_follows_the_rule_table():
    # At the input peaks (e, e_dot) = (i/3, j/3) only rule (i, j) fires, with strength
    # 1, so d_f is the centroid of set (|i| + |j| + 1) // 2: Z on the surface, B in the
    # corners. 301 output points put every output vertex on the grid, where the
    # centroid of the sampled set is the exact one (rounding only).
    g = AdaptiveGains(d_min=0.2, d_max=3.0)
    peaks = np.linspace(-1.0, 1.0, 7)
    d = evaluate(adaptive_fuzzy(g, n_points=301), peaks[:, None], peaks[None, :])
    idx = np.abs(np.arange(-3, 4))
    expected = _df_centroids(g)[(idx[:, None] + idx[None, :] + 1) // 2]
    np.testing.assert_allclose(d, expected, rtol=0, atol=1e-12)
    assert d[3, 3] == pytest.approx(0.2 + 2.8 / 9, abs=1e-12)   # on the surface: Z
    assert d[0, 6] == pytest.approx(3.0 - 2.8 / 9, abs=1e-12)   # farthest corner: B
    # the default 201-point grid misses the vertices: off by less than a grid step
    d201 = evaluate(adaptive_fuzzy(g), peaks[:, None], peaks[None, :])
    np.testing.assert_allclose(d201, expected, rtol=0, atol=2.8 / 200)


@pytest.mark.filterwarnings(  # scikit-fuzzy 0.5 calls np.maximum(a, b, out) positionally
    "ignore:Passing more than 2 positional arguments to np.maximum:DeprecationWarning")
def test_adaptive_factor_is_smallest_on_the_surface_and_grows_away_from_it():
    from skfuzzy import control as ctrl

    from robofdc.fuzzy.system import to_skfuzzy
    g = AdaptiveGains()
    x = np.linspace(-1.2, 1.2, 49)
    # symmetric in the sign of each input and in their exchange (the rule depends on
    # |i| + |j| only; the input partitions are the same and symmetric); rounding only
    d = evaluate(adaptive_fuzzy(g, n_points=301), x[:, None], x[None, :])
    tol = 1e-12
    np.testing.assert_allclose(d, d[::-1, :], rtol=0, atol=tol)
    np.testing.assert_allclose(d, d[:, ::-1], rtol=0, atol=tol)
    np.testing.assert_allclose(d, d.T, rtol=0, atol=tol)
    # smallest on the surface only, largest in the corners; non-decreasing along the
    # axes (e_dot = 0 and, by the symmetry, e = 0) and the diagonal; constant beyond
    # the universe (inputs clamped). Off these lines max-min inference is not monotone:
    # at e_dot = -0.55, going from e = 0.45 to 0.5 the M rules lose activation while S
    # keeps its own, and d_f drops by 0.04.
    centre = d[24, 24]
    assert np.count_nonzero(d > centre) == d.size - 1
    assert centre == pytest.approx(_df_centroids(g)[0], abs=1e-12)
    assert d.max() == d[0, 0] == d[-1, -1] == pytest.approx(_df_centroids(g)[3], abs=1e-12)
    for line in (d[24:, 24], np.diag(d)[24:]):
        assert np.all(np.diff(line) >= -tol)
        assert line[20] > line[0] + 0.9  # by at least one output set spacing (0.93)
    np.testing.assert_allclose(d[44:, :], np.broadcast_to(d[44], (5, 49)), rtol=0, atol=tol)
    # On the default 201-point grid the output vertices are off the grid, and where two
    # firing rules name the same set the max-accumulation clips it at max(t, 1 - t):
    # the centroid ripples along the axis by a few 1e-6 (measured -4.5e-6).
    d201 = evaluate(adaptive_fuzzy(g), x[24:], 0.0)
    assert np.all(np.diff(d201) >= -1e-5) and d201[-1] > d201[0] + 0.9
    # and it is the Mamdani value scikit-fuzzy computes for the same sets and rules
    fz = adaptive_fuzzy(g)
    sim = ctrl.ControlSystemSimulation(to_skfuzzy(fz))
    rng = np.random.default_rng(8)
    e, e_dot = rng.uniform(-1.0, 1.0, 40), rng.uniform(-1.0, 1.0, 40)
    sim.input["e"], sim.input["e_dot"] = e, e_dot
    sim.compute()
    np.testing.assert_allclose(evaluate(fz, e, e_dot), sim.output["out"], rtol=0,
                               atol=1e-9 * (g.d_max - g.d_min))


@pytest.mark.parametrize("e_rad", [1e-4, 1e-2])
def test_amfbvsc_disturbance_switching_enters_the_commanded_acceleration(models, e_rad):
    # adaptation = "disturbance": one tick from rest with e > 0, e_dot = 0, so
    # S2 = k1 e, v2 = S2 + zeta1 S1 = k1 e (1 + zeta1 dt) > 0 and its nominal rate
    # v3 - zeta2 v2 - v1 = zeta1 S2; d_f = F(v2 / (kv e_scale), v2' / (kv e_dot_scale)),
    # kv = k1 + zeta1 k2. The torque differs from the same controller with mu = 0 by
    # M_nom(y) r, r = -d_f mu sat(v2 / boundary) on every joint
    from robofdc.control.gains import BacksteppingGains
    _, nom = models
    q_ref = np.array([0.1, 0.7, -3.0, 0.2, 0.5, 0.1])
    y = (q_ref + e_rad)[None]
    b = BacksteppingGains()
    ad = AdaptiveGains()
    assert ad.adaptation == "disturbance"
    on = AMFBVSC(nom, gains=b, adaptive=ad)
    off = AMFBVSC(nom, gains=b, adaptive=AdaptiveGains(mu_rad_s2=0.0))
    _, t_on = on.step(on.init(y, _ref(q_ref), DT), y, _ref(q_ref), _est(1), DT)
    _, t_off = off.step(off.init(y, _ref(q_ref), DT), y, _ref(q_ref), _est(1), DT)
    v2 = b.k1_per_s * e_rad * (1.0 + b.zeta1_per_s * DT)
    kv = b.k1_per_s + b.zeta1_per_s * b.k2
    d_f = float(evaluate(adaptive_fuzzy(ad), v2 / (kv * ad.e_scale_rad),
                         b.zeta1_per_s * b.k1_per_s * e_rad / (kv * ad.e_dot_scale_rad_s)))
    assert ad.d_min <= d_f <= ad.d_max
    r = -d_f * ad.mu_rad_s2 * min(v2 / ad.boundary_rad_s, 1.0) * np.ones(6)
    np.testing.assert_allclose((t_on - t_off)[0], nom.mass_matrix(y[0]) @ r, rtol=1e-9,
                               atol=1e-12)
    # the printed mu1, mu2 of v3' are not scaled: with mu = 0 it is the MFBVSC
    mf = make_controller("MFBVSC", nom)
    _, t_mf = mf.step(mf.init(y, _ref(q_ref), DT), y, _ref(q_ref), _est(1), DT)
    np.testing.assert_array_equal(t_off, t_mf)


@pytest.mark.parametrize("e_rad", [1e-4, 1e-2])
def test_amfbvsc_scales_switching_gain(models, e_rad):
    # One tick from rest with e > 0, e_dot = 0 (the velocity filter starts at qd_ref):
    # S2 = k1 e, S1 = dt S2, v2 = S2 + zeta1 S1 > 0, v3 = zeta2 v2 + v1 + zeta1 S2 > 0,
    # so the switching pair enters v3' as -(mu1 + mu2) d_f and the commanded error
    # acceleration a = dt (S3' - k1 a) / k2 (Eq. 54, a = 0 before) as
    # -dt (mu1 + mu2) d_f / k2 (Eq. 58). The torque is M_nom(y) (qdd_ref + a) + ...,
    # so against the same controller with mu1 = mu2 = 0 the torque changes by
    # -M_nom(y) dt (mu1 + mu2) d_f / k2 * [1, ..., 1].
    from robofdc.control.gains import BacksteppingGains
    _, nom = models
    q_ref = np.array([0.1, 0.7, -3.0, 0.2, 0.5, 0.1])
    y = (q_ref + e_rad)[None]
    b = BacksteppingGains()
    no_switch = BacksteppingGains(mu1_rad_s3=0.0, mu2_rad_s3=0.0)
    dtau = {}
    d_f = {}
    for key, ad in (("small", AdaptiveGains(adaptation="printed", d_min=0.1, d_max=0.2)),
                    ("large", AdaptiveGains(adaptation="printed", d_min=5.0, d_max=6.0))):
        on, off = AMFBVSC(nom, gains=b, adaptive=ad), AMFBVSC(nom, gains=no_switch, adaptive=ad)
        _, t_on = on.step(on.init(y, _ref(q_ref), DT), y, _ref(q_ref), _est(1), DT)
        _, t_off = off.step(off.init(y, _ref(q_ref), DT), y, _ref(q_ref), _est(1), DT)
        dtau[key] = (t_on - t_off)[0]
        d_f[key] = float(evaluate(adaptive_fuzzy(ad), e_rad / ad.e_scale_rad, 0.0))
        a = -DT * (b.mu1_rad_s3 + b.mu2_rad_s3) * d_f[key] / b.k2 * np.ones(6)
        # same RNEA on both sides, linear in the acceleration: rounding of ~100 N*m
        np.testing.assert_allclose(dtau[key], nom.mass_matrix(y[0]) @ a, rtol=1e-9, atol=1e-12)
        # the commanded acceleration falls on every joint: back towards the reference
        np.testing.assert_allclose(np.linalg.solve(nom.mass_matrix(y[0]), dtau[key]), a,
                                   rtol=1e-8, atol=0)
    if e_rad >= AdaptiveGains().e_scale_rad:
        # saturated e, e_dot = 0: rule (PoH, Ze) -> M alone, d_f = d_min + 2/3 of the
        # range (off by 8e-6 of the range: M's vertices are off the 201-point grid)
        for key, (lo, hi) in (("small", (0.1, 0.2)), ("large", (5.0, 6.0))):
            assert d_f[key] == pytest.approx(lo + 2.0 * (hi - lo) / 3.0, abs=1e-4 * (hi - lo))
    # the effect is proportional to d_f: 26-34 times larger for the large range
    assert d_f["large"] / d_f["small"] > 25
    np.testing.assert_allclose(dtau["large"] / dtau["small"], d_f["large"] / d_f["small"],
                               rtol=1e-9)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_batch_rows_equal_single_runs(models, name):
    _, nom = models
    ctl = make_controller(name, nom)
    rng = np.random.default_rng(3)
    q_ref = np.array([0.1, 0.7, -3.0, 0.2, 0.5, 0.1])
    ys = q_ref + 1e-3 * rng.standard_normal((3, 20, 6))
    est = ObserverOutput(*(0.1 * rng.standard_normal((6, 3, 20, 6))))
    ref = _ref(q_ref)
    sb = ctl.init(ys[:, 0], ref, DT)
    singles = [ctl.init(ys[i:i + 1, 0], ref, DT) for i in range(3)]
    for k in range(20):
        ek = ObserverOutput(*(np.ascontiguousarray(a[:, k]) for a in est))
        sb, tb = ctl.step(sb, np.ascontiguousarray(ys[:, k]), ref, ek, DT)
        for i in range(3):
            ei = ObserverOutput(*(np.ascontiguousarray(a[i:i + 1, k]) for a in est))
            singles[i], ti = ctl.step(singles[i], np.ascontiguousarray(ys[i:i + 1, k]), ref, ei, DT)
            np.testing.assert_array_equal(tb[i], ti[0])  # same kernel per row: bit-identical


@pytest.mark.parametrize("name", ["CTC", *CONTROLLERS])
def test_parallel_batch_kernels_equal_the_serial_ones(models, monkeypatch, name):
    """Small batches run the serial kernel, large ones (``use_parallel``) the threaded
    one: the same rows, bit for bit. A per-run reference (read-only rows, as a
    broadcast view gives them) and a shared one run the one compiled kernel."""
    import robofdc.control.bvsc as bvsc
    import robofdc.control.ctc as ctc
    import robofdc.control.vsc as vsc
    import robofdc.sim.plant as plant_module
    from robofdc.control import ComputedTorquePID
    _, nom = models
    ctl = ComputedTorquePID(nom, 30.0, 50.0) if name == "CTC" else make_controller(name, nom)
    serial_kernel = {"CTC": ctc._ctc_serial, "VSC": vsc.vsc_serial}.get(name, bvsc.bvsc_serial)
    rng = np.random.default_rng(4)
    q_ref = np.array([0.1, 0.7, -3.0, 0.2, 0.5, 0.1])
    ys = q_ref + 1e-3 * rng.standard_normal((4, 15, 6))
    est = ObserverOutput(*(0.1 * rng.standard_normal((6, 4, 15, 6))))
    rows = np.broadcast_to(q_ref, (4, 6)).copy()
    rows.flags.writeable = False
    per_run = Reference(rows, np.zeros((4, 6)), np.zeros((4, 6)))

    def run(ref):
        st, taus = ctl.init(ys[:, 0], ref, DT), []
        for k in range(15):
            ek = ObserverOutput(*(np.ascontiguousarray(a[:, k]) for a in est))
            st, tau = ctl.step(st, np.ascontiguousarray(ys[:, k]), ref, ek, DT)
            taus.append(tau)
        return np.array(taus)

    serial = run(_ref(q_ref))
    compiled = len(serial_kernel.signatures)
    np.testing.assert_array_equal(run(per_run), serial)
    assert len(serial_kernel.signatures) == compiled  # not compiled again for read-only rows
    if plant_module.nb.get_num_threads() > 1:
        monkeypatch.setattr(plant_module, "PARALLEL_MIN_RUNS", 2)
        assert plant_module.use_parallel(4)
        np.testing.assert_array_equal(run(_ref(q_ref)), serial)


def test_realtime_loop_equals_simulator(models):
    from robofdc.observers import observer_bank
    plant, nom = models
    s = Scenario()
    ctl = make_controller("AMFBVSC", nom)
    obs = observer_bank(nom)["ANHVSO"]
    fb = FaultBatch.from_specs([FaultSpec("actuator-sensor", joint=(2,), onset_s=0.1)] * 2)
    # torque noise off: the real-time loop's observer reads the commanded torque
    res = simulate(plant, ctl, s.trajectory, fb, dt=DT, n_steps=250, seed=0,
                   position_std=s.noise.position_std, torque_std=np.zeros(6),
                   observers={"ANHVSO": obs}, feedback="ANHVSO")
    ref = s.trajectory.evaluate(res.t)
    loop = RealTimeLoop(ctl, obs, DT, res.y[0, 0], ref.qd[0])
    for k in range(250):
        tau = loop.step(np.ascontiguousarray(res.y[0, k]), ref.q[k], ref.qd[k], ref.qdd[k])
        np.testing.assert_array_equal(tau, res.tau[0, k])
