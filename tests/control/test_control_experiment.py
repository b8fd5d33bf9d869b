"""The fault-tolerance experiment: metrics, the chattering and fault-effect orderings
on a short run, atomic outputs."""

import dataclasses
import json

import numpy as np
import pytest

from robofdc.experiments.control import chattering_index, run_control_experiment
from robofdc.scenario import ModelMismatch, Scenario


def test_chattering_index_separates_smooth_from_switching():
    t = np.arange(2000) * 1e-3
    smooth = np.sin(2 * np.pi * 0.5 * t)[:, None]
    switching = smooth + 0.5 * np.sign(np.sin(2 * np.pi * 200 * t))[:, None]
    assert chattering_index(smooth, 1e-3, 50.0)[0] < 1e-3
    assert chattering_index(switching, 1e-3, 50.0)[0] > 0.1
    assert chattering_index(np.ones((100, 2)), 1e-3, 50.0).tolist() == [0.0, 0.0]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    # the paper's conditions: the scaled (uncertain) nominal model
    s = Scenario(model=ModelMismatch(source="scaled"))
    s = dataclasses.replace(s, fault=dataclasses.replace(s.fault, onset_s=0.7))
    out = tmp_path_factory.mktemp("ctl")
    res = run_control_experiment(s, controllers=["VSC", "BVSC", "AMFBVSC"], duration=1.2,
                                 seed=1, out_dir=out)
    return res, out


def test_metrics_layout(result):
    res, out = result
    m = res["metrics"]
    assert list(m) == ["VSC", "BVSC", "AMFBVSC"]
    for by_fault in m.values():
        assert list(by_fault) == ["normal", "actuator", "sensor", "actuator-sensor"]
        for cond, mm in by_fault.items():
            assert mm["finite"]
            assert len(mm["rms_tracking_error_rad"]) == 6
            if cond == "normal":
                assert max(mm["max_position_difference_rad"]) == 0.0
    on_disk = json.loads((out / "control_metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(m))
    for name in ("fig08_position_tracking.png", "fig09_actuator_position_difference.png",
                 "fig10_sensor_position_difference.png",
                 "fig11_actuator-sensor_position_difference.png"):
        assert (out / name).stat().st_size > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_bvsc_chatters_less_than_vsc(result):
    m = result[0]["metrics"]
    for cond in m["VSC"]:
        assert (np.array(m["BVSC"][cond]["chattering_index"])
                < np.array(m["VSC"][cond]["chattering_index"])).all()


def test_sensor_offset_compensated_by_amfbvsc(result):
    # BVSC tracks the biased measurement: the true position moves by the offset
    m = result[0]["metrics"]
    b = np.deg2rad(0.015)
    assert m["BVSC"]["sensor"]["at_fault_joint"]["max_position_difference_rad"] > 0.8 * b
    assert m["AMFBVSC"]["sensor"]["at_fault_joint"]["max_position_difference_rad"] < 0.5 * b


def test_observer_network_trained_per_controller_on_other_noise(result, tmp_path):
    # default: no network; with train_network the controllers that read the ANHVSO get
    # a network trained on fault-free runs of themselves, noise from another seed
    meta = json.loads((result[1] / "control_run.json").read_text())
    assert meta["observer_per_controller"]["VSC"] == "ANHVSO (no torque network)"
    from robofdc.control.gains import ControlSettings
    s = Scenario()
    s = dataclasses.replace(s, fault=dataclasses.replace(s.fault, onset_s=0.6))
    res = run_control_experiment(s, ControlSettings(train_network=True),
                                 controllers=["VSC", "BVSC"], faults=["actuator"],
                                 duration=0.8, seed=1, transient_s=0.5)
    per = res["meta"]["observer_per_controller"]
    assert "trained on fault-free runs of this controller (seed 1001" in per["VSC"]
    assert per["BVSC"] == "ANHVSO (no torque network)"
    assert all(m["finite"] for m in res["metrics"]["VSC"].values())


def test_per_run_references_shared_by_each_fault_and_its_normal_run(result):
    # default: every condition on the base reference
    meta = result[0]["meta"]["reference"]
    assert meta["variation"] == "fixed"
    assert meta["per_condition"]["sensor"]["amplitude_scale"] == [1.0] * 6
    s = Scenario()
    s = dataclasses.replace(s, fault=dataclasses.replace(s.fault, onset_s=0.4),
                            trajectory=dataclasses.replace(s.trajectory, variation="per-run"))
    res = run_control_experiment(s, controllers=["BVSC"], duration=0.6, seed=3,
                                 transient_s=0.3, keep_runs=True)
    faulty, normal = res["runs"]["BVSC"]
    np.testing.assert_array_equal(faulty.q_ref, normal.q_ref)    # the pair shares it
    assert not np.array_equal(faulty.q_ref[1], faulty.q_ref[2])  # conditions differ
    ref = s.trajectory.draw(3, 4)
    np.testing.assert_array_equal(faulty.references.phase, ref.phase)
    per = res["meta"]["reference"]["per_condition"]
    assert res["meta"]["reference"]["variation"] == "per-run"
    np.testing.assert_allclose(per["actuator"]["phase_deg"], np.rad2deg(ref.phase[1]))
    # the fault's effect is what remains: the normal condition's difference is zero
    assert max(res["metrics"]["BVSC"]["normal"]["max_position_difference_rad"]) == 0.0


def _short(onset=0.6, model=ModelMismatch(source="scaled")):
    s = Scenario(model=model)
    return dataclasses.replace(s, fault=dataclasses.replace(s.fault, onset_s=onset))


def test_disturbance_adaptation_rejects_the_actuator_fault_better_than_mfbvsc():
    # the AMFBVSC's switching acceleration enters v2' where the 0.2 N*m fault torque
    # does (adaptation = "disturbance", the default); the MFBVSC has none. The default
    # (identified) nominal model: the scaled one leaves 14 N*m of Coulomb friction on
    # joint 2 unmodelled, beyond the switching's reach (docs/method-control.md)
    res = run_control_experiment(_short(model=ModelMismatch()), controllers=["MFBVSC", "AMFBVSC"],
                                 faults=["actuator"], duration=1.2, seed=1, transient_s=0.5)
    m = {n: res["metrics"][n]["actuator"] for n in ("MFBVSC", "AMFBVSC")}
    assert all(mm["finite"] for mm in m.values())
    amf, mf = (m[n]["at_fault_joint"]["max_position_difference_rad"] for n in ("AMFBVSC", "MFBVSC"))
    assert amf < 0.5 * mf
    amf, mf = (m[n]["at_fault_joint"]["rms_position_difference_rad"] for n in ("AMFBVSC", "MFBVSC"))
    assert amf < 0.5 * mf
    # the added switching is at most d_max * mu = 3 rad/s^2 times the inertia
    assert max(m["AMFBVSC"]["max_abs_torque_Nm"]) < max(m["MFBVSC"]["max_abs_torque_Nm"]) + 20.0


def test_printed_adaptation_reproduces_the_former_amfbvsc():
    # adaptation = "printed" is the former AMFBVSC (d_f scales mu1, mu2 of v3'): its
    # metrics on this short run, written as exact binary floats, as that code gave them.
    # Equal to 1e-7 relative, not bit for bit: the fuzzy engine's centroid sums have
    # since been regrouped (prefix sums, robofdc.fuzzy.envelope), which moves the
    # rounding (measured: 7e-9 relative); a change of the law moves them by percent
    from robofdc.control.gains import ControlSettings
    res = run_control_experiment(_short(), ControlSettings(adaptation="printed"),
                                 controllers=["AMFBVSC"], faults=["actuator"], duration=0.8,
                                 seed=1, transient_s=0.5)
    m = res["metrics"]["AMFBVSC"]["actuator"]
    former = {
        "max_position_difference_rad": ["0x1.12bfbb8c70000p-17", "0x1.24721ef478000p-14",
                                        "0x1.e05b7ecc00000p-17"],
        "rms_tracking_error_rad": ["0x1.0dbcf70b84d75p-9", "0x1.b2e77b2029537p-11",
                                   "0x1.5914fabf13d75p-10"],
        "control_effort_Nm": ["0x1.7551d8903f12cp+4", "0x1.4a5e0e2f8d994p+5",
                              "0x1.e38cadab677f2p+3"],
    }
    for key, values in former.items():
        np.testing.assert_allclose(m[key][:3], [float.fromhex(v) for v in values], rtol=1e-7,
                                   atol=0, err_msg=key)
