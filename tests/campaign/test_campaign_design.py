"""Campaign designs: expansion, per-point seeds, hashes and one-line errors."""

import pytest

from robofdc.campaign import build_campaign, point_scenario
from robofdc.campaign.design import point_seed
from robofdc.errors import ConfigError


def _doc(**campaign):
    return {"simulation": {"duration_s": 1.2},
            "diagnosis": {"warmup_s": 0.4, "window_s": 0.1, "onset_min_s": 0.5, "onset_max_s": 0.9},
            "fault": {"onset_s": 0.7},
            "campaign": {"design": "grid", **campaign},
            "sweep": {"noise_position_deg": [0.001, 0.002],
                      "fault_kind": ["actuator", "sensor", "none"]}}


def test_grid_is_the_product_in_key_order_with_replicates():
    c = build_campaign(_doc(replicates=2))
    assert len(c.points) == 2 * 3 * 2
    assert [p.values for p in c.points[:3]] == [
        {"noise_position_deg": 0.001, "fault_kind": k} for k in ("actuator", "sensor", "none")]
    assert c.points[6].values == c.points[0].values and c.points[6].seed != c.points[0].seed
    assert [p.seed for p in c.points] == [point_seed(0, i) for i in range(12)]


def test_point_scenario_applies_values_scale_and_seed():
    doc = _doc(runs_per_point=3)
    doc["sweep"] = {"fault_scale": [2.0], "fault_kind": ["actuator"], "mass_scale": [1.1],
                    "noise_torque_Nm": [0.05]}
    c = build_campaign(doc)
    sc = point_scenario(c, c.points[0])
    assert sc.fault.kind == "actuator" and sc.fault.actuator_Nm == pytest.approx(0.4)
    assert sc.fault.sensor_deg == pytest.approx(0.03)
    assert sc.model.mass_scale == 1.1 and sc.noise.torque_Nm == (0.05,) * 6
    assert sc.simulation.runs == 3 and sc.simulation.seed == c.points[0].seed


def test_random_points_do_not_depend_on_the_number_of_points():
    doc = _doc()
    doc["campaign"] = {"design": "random", "points": 5, "seed": 7}
    doc["sweep"] = {"noise_position_deg": {"low": 1e-4, "high": 1e-2, "log": True},
                    "fault_joint": {"low": 1, "high": 6}, "fault_kind": ["actuator", "sensor"],
                    "onset_s": {"low": 0.6, "high": 0.9}}
    a = build_campaign(doc)
    doc["campaign"]["points"] = 9
    b = build_campaign(doc)
    assert a.points == b.points[:5]
    assert a.design_hash != b.design_hash
    for p in b.points:
        assert 1e-4 <= p.values["noise_position_deg"] <= 1e-2
        assert p.values["fault_joint"] in range(1, 7)


def test_hash_is_stable_and_follows_every_section():
    assert build_campaign(_doc()).design_hash == build_campaign(_doc()).design_hash
    doc = _doc()
    doc["observers"] = {}
    assert build_campaign(doc).design_hash == build_campaign(_doc()).design_hash
    doc["simulation"]["duration_s"] = 1.3
    assert build_campaign(doc).design_hash != build_campaign(_doc()).design_hash


@pytest.mark.parametrize("edit, fragment", [
    (lambda d: d["sweep"].update(bogus=[1]), "sweep.bogus"),
    (lambda d: d["sweep"].update(noise_position_deg=[-1.0]), "sweep.noise_position_deg"),
    (lambda d: d["sweep"].update(fault_joint=[7]), "sweep.fault_joint"),
    (lambda d: d["sweep"].update(fault_kind=["broken"]), "sweep.fault_kind"),
    (lambda d: d["sweep"].update(fault_kind={"low": 1, "high": 2}), "sweep.fault_kind"),
    (lambda d: d["sweep"].update(onset_s=[5.0]), "sweep.onset_s"),
    (lambda d: d["sweep"].update(mass_scale=[]), "sweep.mass_scale"),
    (lambda d: d["sweep"].update(mass_scale=[1.0, 1.0]), "sweep.mass_scale"),
    (lambda d: d.update(sweep={}), "sweep"),
    (lambda d: d["campaign"].update(design="latin"), "campaign.design"),
    (lambda d: d["campaign"].update(points=3), "campaign.points"),
    (lambda d: d["campaign"].update(runs_per_point=0), "campaign.runs_per_point"),
    (lambda d: d["campaign"].update(detector_quantile=1.0), "campaign.detector_quantile"),
    (lambda d: d["campaign"].update(classifier_samples=10), "campaign.classifier_samples"),
    (lambda d: d.update(extra={}), "extra"),
])
def test_bad_values_raise_one_line_naming_the_key(edit, fragment):
    doc = _doc()
    edit(doc)
    with pytest.raises(ConfigError) as info:
        build_campaign(doc)
    msg = str(info.value)
    assert msg.startswith(fragment) and "\n" not in msg


def test_random_range_errors():
    doc = _doc()
    doc["campaign"] = {"design": "random", "points": 2}
    doc["sweep"] = {"noise_position_deg": {"low": 0.01, "high": 0.001}}
    with pytest.raises(ConfigError, match=r"^sweep\.noise_position_deg\.high"):
        build_campaign(doc)
    doc["sweep"] = {"noise_position_deg": {"low": 0.0, "high": 0.01, "log": True}}
    with pytest.raises(ConfigError, match=r"^sweep\.noise_position_deg\.low"):
        build_campaign(doc)
    doc["sweep"] = {"noise_position_deg": {"lo": 0.0}}
    with pytest.raises(ConfigError, match=r"^sweep\.noise_position_deg"):
        build_campaign(doc)


def test_a_campaign_on_another_robot_follows_its_joints():
    doc = _doc()
    doc["robot"] = {"name": "panda"}
    doc["sweep"] = {"fault_joint": [1, 7], "noise_torque_Nm": [0.05]}
    c = build_campaign(doc)
    sc = point_scenario(c, c.points[1])
    assert sc.robot.name == "panda" and sc.fault.joint == (7,)
    assert sc.noise.torque_Nm == (0.05,) * 7 and sc.trajectory.n_joints == 7
    doc["sweep"] = {"fault_joint": [8]}
    with pytest.raises(ConfigError, match=r"^sweep\.fault_joint: expected an integer <= 7"):
        build_campaign(doc)
