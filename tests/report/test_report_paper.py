"""The quoted numbers of the paper: internally consistent and marked as quoted."""

import pytest

from robofdc.report import paper


@pytest.mark.parametrize("table", [paper.TABLE3, paper.TABLE4], ids=["table3", "table4"])
def test_averages_match_the_class_values(table):
    # the paper prints one decimal and truncates as often as it rounds: 0.1 points
    for name, row in table.items():
        mean = sum(row[c] for c in paper.ROWS[:4]) / 4
        assert abs(mean - row["average"]) <= 0.1, name


def test_table3_agrees_with_the_diagnosis_stage_copy():
    from robofdc.diagnosis import PAPER_TABLE3
    assert {k: dict(v) for k, v in paper.TABLE3.items()} == PAPER_TABLE3


def test_quoted_values_are_read_only_and_marked():
    with pytest.raises(TypeError):
        paper.TABLE3["ANHVSO"]["normal"] = 0.0
    doc = paper.as_json()
    assert doc["quoted"] is True
    assert doc["ftc_deviation_rad"] == {"actuator": 0.2e-3, "sensor": 1e-3,
                                        "actuator-sensor": 0.25e-3}
    assert set(doc["table4_percent"]) == {"ALFPIDO", "FALFEFLO", "ALFEPIO", "FPIFLO", "ALEPIO"}
