"""Control campaigns: a 2-point campaign end to end on Dask (shards, resume, order
shares recomputed from the shards, figure, report section), robot sweeps and the
one-line refusals of bad configurations."""

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from robofdc.campaign import build_campaign, load_campaign, point_scenario, run_campaign
from robofdc.campaign.control_design import CHAIN, point_control_settings
from robofdc.campaign.control_results import (FIGURE_FILE, METRICS_FILE,
                                              load_control_results, write_control_results)
from robofdc.campaign.design import point_sections
from robofdc.campaign.tasks import SHARDS, shard_path
from robofdc.errors import ConfigError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CONFIG = (EXAMPLES / "control-campaign-small.toml").read_text()
FAULTS = ("actuator", "sensor", "actuator-sensor")


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """The campaign, run once on a LocalCluster of 2 workers."""
    path = tmp_path_factory.mktemp("cfg") / "control.toml"
    path.write_text(CONFIG)
    out = tmp_path_factory.mktemp("out")
    summary = run_campaign(load_campaign(path), out, workers=2)
    return path, out, summary


def _same(a, b) -> bool:
    norm = (lambda v: "NaN" if isinstance(v, float) and math.isnan(v) else
            [norm(x) for x in v] if isinstance(v, list) else v)
    return a.schema == b.schema and all(
        {k: norm(v) for k, v in r.items()} == {k: norm(v) for k, v in s.items()}
        for r, s in zip(a.to_pylist(), b.to_pylist())) and a.num_rows == b.num_rows


def test_two_points_end_to_end(done):
    path, out, s = done
    assert s["computed"] == 2 and s["reused"] == 0 and not s["crashed"]
    assert s["nonfinite_runs"] == 0 and s["metrics"] == str(out / METRICS_FILE)
    assert (out / FIGURE_FILE).stat().st_size > 10_000
    assert not [p for p in out.rglob(".*")]
    t = pq.read_table(shard_path(out, 1))
    assert t.num_rows == 4 * 4  # controllers x (normal + 3 faults), one run
    rows = t.to_pylist()
    assert {r["controller"] for r in rows} == set(CHAIN)
    assert {r["condition"] for r in rows} == {"normal", *FAULTS}
    for r in rows:
        assert r["robot"] == "puma560" and r["mass_scale"] == 1.2 and r["finite"]
        assert r["fault_joint"] == 2 and len(r["max_dev_rad"]) == 6
        assert r["max_dev_fault_joint_rad"] == r["max_dev_rad"][1] == r["max_dev_j2_rad"]
        assert r["max_dev_j3_rad"] == r["max_dev_rad"][2]
        assert 0.0 <= r["chattering_fault_joint"] <= 1.0
        # the PUMA 560 model states no effort limit: NaN limits, no ratio
        assert not r["has_effort_limit"] and all(math.isnan(x) for x in r["peak_tau_over_limit"])
        assert max(r["peak_tau_Nm"]) > 1.0
        if r["condition"] == "normal":
            assert max(r["max_dev_rad"]) == 0.0
        else:
            assert r["max_dev_fault_joint_rad"] > 0.0
    meta = json.loads(t.schema.metadata[b"robofdc.point"])
    assert meta["values"] == {"mass_scale": 1.2}


def test_order_shares_are_those_of_the_shards(done):
    _, out, _ = done
    doc = json.loads((out / METRICS_FILE).read_text())
    rows = [r for i in range(2) for r in pq.read_table(shard_path(out, i)).to_pylist()]
    assert doc["points"] == 2 and doc["chain"] == list(CHAIN)
    for f in FAULTS:
        dev = {(r["point"], r["controller"]): r["max_dev_fault_joint_rad"]
               for r in rows if r["condition"] == f}
        held = [all(dev[p, a] < dev[p, b] for a, b in zip(CHAIN, CHAIN[1:])) for p in (0, 1)]
        o = doc["order"][f]
        assert o["chain"]["holds"] == sum(held) and o["chain"]["share"] == sum(held) / 2
        assert [x["point"] for x in o["fails"]] == [p for p in (0, 1) if not held[p]]
        for link in o["links"]:
            a, b = link["better"], link["worse"]
            ratios = [dev[p, b] / dev[p, a] for p in (0, 1)]
            assert link["holds"] == sum(x > 1 for x in ratios)
            assert link["ratio"]["median"] == pytest.approx(float(np.median(ratios)), rel=1e-12)
            assert link["ratio"]["min"] == pytest.approx(min(ratios), rel=1e-12)
        entry = doc["by_parameter"]["mass_scale"]
        assert entry["levels"] == [0.9, 1.2]
        assert entry[f]["chain_share"] == [float(h) for h in held]
    assert doc["effort_limit_Nm"] == {"puma560": None}
    assert set(doc["controllers_summary"]) == set(CHAIN)


def test_resume_recomputes_only_the_missing_shard(done, tmp_path):
    import shutil
    path, ref, _ = done
    out = tmp_path / "copy"
    shutil.copytree(ref, out)
    shard_path(out, 1).unlink()
    (out / SHARDS / ".point-000001.parquet.x.tmp").write_bytes(b"partial")
    (out / METRICS_FILE).unlink()
    s = run_campaign(load_campaign(path), out, workers=1)
    assert s["computed"] == 1 and s["reused"] == 1 and s["temporaries_removed"] == 1
    assert _same(pq.read_table(shard_path(out, 1)), pq.read_table(shard_path(ref, 1)))
    assert json.loads((out / METRICS_FILE).read_text()) == \
        json.loads((ref / METRICS_FILE).read_text())
    # the aggregation alone, in this process, gives the same document
    write_control_results(load_campaign(path), out, figures=False)
    assert json.loads((out / METRICS_FILE).read_text()) == \
        json.loads((ref / METRICS_FILE).read_text())


def test_report_section_shows_the_order_and_the_figure(done, tmp_path):
    from robofdc.report import render
    from robofdc.report.control_campaign import FIGURE, section
    _, out, _ = done
    doc, fig = load_control_results(out)
    html = section({"control_campaign": doc, "control_campaign_dir": str(out)}, {FIGURE: fig})
    assert html.startswith("<h2>Control campaign") and "data:image/png;base64," in html
    for f in FAULTS:
        o = doc["order"][f]
        assert f"{o['chain']['holds']} ({100 * o['chain']['share']:.1f} %)" in html
    assert "PUMA" not in html and "puma560: none stated by the model" in html
    assert section({}, {}) == ""
    assert "Control campaign" in render({"control_campaign": doc}, {FIGURE: fig})
    assert "Control campaign" not in render({}, {})
    with pytest.raises(ConfigError) as e:
        load_control_results(tmp_path)
    assert str(e.value).startswith("--control-campaign: expected a finished control campaign")


def test_the_full_example_is_a_valid_design():
    c = load_campaign(EXAMPLES / "control-campaign.toml")
    assert c.settings.kind == "control" and len(c.points) == 48
    assert list(c.robots) == ["puma560", "panda"]
    assert {k for p in c.points for k in p.values} == {
        "robot", "mass_scale", "inertia_scale", "model_friction", "noise_scale",
        "actuator_Nm", "sensor_deg"}


def _doc(**over):
    doc = {"simulation": {"duration_s": 0.8}, "fault": {"onset_s": 0.4},
           "campaign": {"kind": "control"}, "control_campaign": {"transient_s": 0.2},
           "sweep": {"mass_scale": [0.9, 1.2]}}
    for key, value in over.items():
        section, _, name = key.partition("__")
        if name:
            doc[section] = {**doc.get(section, {}), name: value}
        else:
            doc[section] = value
    return doc


def test_robot_sweep_gives_each_robot_its_defaults_and_noise_settings_follow():
    c = build_campaign(_doc(sweep={"robot": ["puma560", "panda"], "noise_scale": [1.0, 3.0]}))
    assert list(c.robots) == ["puma560", "panda"] and len(c.points) == 4
    by = {(p.values["robot"], p.values["noise_scale"]): p for p in c.points}
    panda = point_scenario(c, by["panda", 3.0])
    assert panda.robot.name == "panda" and len(panda.noise.torque_Nm) == 7
    assert panda.noise.torque_Nm[0] == pytest.approx(3 * 0.0121)
    assert panda.noise.position_deg[0] == pytest.approx(0.003)
    base = point_sections(c, by["panda", 1.0])["control"]
    assert base.fuzzy_u_gain == pytest.approx(0.03808)  # docs/robots.md, the rho rule
    ctl = point_control_settings(point_sections(c, by["panda", 3.0]), by["panda", 3.0].values)
    assert ctl.jump_threshold_rad == pytest.approx(3 * base.jump_threshold_rad)
    assert ctl.adapt_boundary_rad_s == pytest.approx(3 * base.adapt_boundary_rad_s)
    puma = point_scenario(c, by["puma560", 1.0])
    assert len(puma.noise.torque_Nm) == 6 and point_sections(
        c, by["puma560", 1.0])["control"].fuzzy_u_gain == 1.0
    off = build_campaign(_doc(sweep={"noise_scale": [2.0]}, control_campaign__follow_noise=False))
    p = off.points[0]
    assert point_control_settings(point_sections(off, p), p.values) == off.sections["control"]
    assert c.design_hash != build_campaign(_doc(sweep={"robot": ["puma560"],
                                                       "noise_scale": [1.0, 3.0]})).design_hash


@pytest.mark.parametrize("over, start", [
    ({"campaign__kind": "both"}, "campaign.kind: expected one of ['observers', 'control']"),
    ({"sweep": {"fault_kind": ["actuator"]}}, "sweep.fault_kind: expected no fault_kind"),
    ({"campaign__classifier": False}, "campaign.classifier: expected no detector"),
    ({"diagnosis": {"window_s": 0.1}}, "diagnosis: expected a section among"),
    ({"campaign__kind": "observers", "control_campaign": {}},
     "control_campaign: expected a section among"),
    ({"campaign": {}, "control_campaign": None, "sweep": {"robot": ["panda"]}},
     "sweep.robot: expected a control campaign"),
    ({"sweep": {"robot": ["kuka"]}}, "sweep.robot: expected one of"),
    ({"sweep": {"robot": {"low": 1, "high": 2}}}, "sweep.robot: expected a list of robot names"),
    ({"sweep": {"robot": ["panda"]}, "robot": {"name": "ur5"}}, "robot.name: expected no [robot]"),
    ({"sweep": {"noise_scale": [0.0]}}, "sweep.noise_scale: expected a number > 0"),
    ({"sweep": {"model_friction": ["yes"]}}, "sweep.model_friction: expected true or false"),
    ({"control_campaign__controllers": ["BVSC", "FBVSC"]},
     "control_campaign.controllers: expected a list holding BVSC, FBVSC, MFBVSC"),
    ({"control_campaign__controllers": ["PID"]}, "control_campaign.controllers: expected distinct"),
    ({"control_campaign__faults": ["fire"]}, "control_campaign.faults: expected 'all' or one of"),
    ({"fault__onset_s": 0.1}, "fault.onset_s: expected onsets in [transient_s"),
    ({"sweep": {"onset_s": [0.4, 0.75]}}, "sweep.onset_s: expected onsets in [transient_s"),
    ({"control_campaign__transient_s": 0.75}, "control_campaign.transient_s: expected a time <"),
    ({"control__k2": -1.0}, "control.k2: expected a number > 0"),
])
def test_bad_values_are_one_line_errors(over, start):
    doc = _doc(**{k: v for k, v in over.items() if v is not None})
    for k, v in over.items():
        if v is None:
            doc.pop(k)
    with pytest.raises(ConfigError) as e:
        build_campaign(doc)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(start), msg
