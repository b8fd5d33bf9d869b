"""The comparison with the paper, derived from a stand-in metrics dictionary."""

import json

import pytest

from robofdc.report import compare_with_paper


def test_compare_with_paper_derives_differences(metrics):
    comp, diffs = compare_with_paper(metrics)
    t3 = comp["table3"]["ANHVSO"]["average"]
    assert t3["paper"] == 98.7 and t3["ours"] == pytest.approx(88.5)
    assert any("Table 3, SVM + ANHVSO" in d and "-10.2 points" in d for d in diffs)
    assert any("Stage 'detection' is missing" in d for d in diffs)
    assert any("Split: Table 3 here is split by run" in d for d in diffs)
    # stand-in FTC: AMFBVSC 1e-4 < FBVSC 3e-4 < BVSC 4e-4, the paper's order holds
    assert comp["ftc_order"]["actuator"] == {"order_ours": ["AMFBVSC", "FBVSC", "BVSC"],
                                             "claim_holds": True}
    assert comp["ftc"]["sensor"]["ratio_ours_to_paper"] == pytest.approx(0.1)
    assert any("Fig. 10 (sensor fault)" in d for d in diffs)
    json.dumps(comp)


def test_compare_reports_a_broken_claim(metrics):
    m = metrics["control"]["metrics"]
    m["AMFBVSC"]["actuator"]["at_fault_joint"]["max_position_difference_rad"] = 1.0
    comp, diffs = compare_with_paper(metrics)
    assert comp["ftc_order"]["actuator"]["claim_holds"] is False
    assert any("Fig. 9 (actuator fault): the paper has AMFBVSC < FBVSC < BVSC" in d
               for d in diffs)


def test_classical_baseline_and_confound_in_the_differences(metrics):
    m = metrics
    m["diagnosis"]["classical"] = {"accuracy": {"normal": 0.9, "actuator": 0.1, "sensor": 0.9,
                                                "actuator-sensor": 0.1, "average": 0.5}}
    m["diagnosis"]["confound"] = {"time_only_accuracy": 0.4}
    comp, diffs = compare_with_paper(m)
    assert comp["svm_minus_classical_pp"] == pytest.approx(88.5 - 50.0)
    assert any("the SVM beats the rules" in d for d in diffs)
    assert any("start time alone scores 40.0 %" in d for d in diffs)
    m["diagnosis"]["classical"]["accuracy"]["average"] = 0.95
    m["diagnosis"]["confound"]["time_only_accuracy"] = 0.26
    _, diffs = compare_with_paper(m)
    assert any("does not beat the rules" in d for d in diffs)
    assert not any("Confound" in d for d in diffs)
