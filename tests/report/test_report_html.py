"""The HTML report: self-contained, every figure embedded, quoted numbers marked.

The tables are read back with the standard library's HTML parser, so each number is
checked in its row and column, with the cell's class (``quoted`` for the paper's
values, ``ours`` for measured ones).
"""

import base64
import re
from html.parser import HTMLParser

import pytest

from robofdc.report import html as report_html
from robofdc.report import paper

CONTROLLERS = ("VSC", "BVSC", "FBVSC", "MFBVSC", "AMFBVSC")
FAULTS = ("actuator", "sensor", "actuator-sensor")


class _Tables(HTMLParser):
    """Every ``<table>`` of a page, with the text of the ``<h2>``/``<h3>`` before it."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tables = []
        self._heading = None
        self._htext = None
        self._table = self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        if tag in ("h2", "h3"):
            self._htext = []
        elif tag == "table":
            self._table = {"heading": self._heading, "head": None, "rows": []}
        elif tag == "tr" and self._table is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = (tag, [], dict(attrs).get("class") or "")

    def handle_endtag(self, tag):
        if tag in ("h2", "h3") and self._htext is not None:
            self._heading = " ".join("".join(self._htext).split())
            self._htext = None
        elif tag in ("td", "th") and self._cell is not None:
            kind, text, cls = self._cell
            self._row.append((kind, " ".join("".join(text).split()), cls))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if self._row and all(c[0] == "th" for c in self._row):
                self._table["head"] = [c[1] for c in self._row]
            else:
                self._table["rows"].append([(c[1], c[2]) for c in self._row])
            self._row = None
        elif tag == "table" and self._table is not None:
            self.tables.append(self._table)
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1].append(data)
        elif self._htext is not None:
            self._htext.append(data)


def _table(doc, heading):
    """(header texts, {first-cell text: row of (text, class) cells}) of the one table
    whose heading starts with ``heading``."""
    p = _Tables()
    p.feed(doc)
    found = [t for t in p.tables if (t["heading"] or "").startswith(heading)]
    assert len(found) == 1, [t["heading"] for t in p.tables]
    rows = {}
    for row in found[0]["rows"]:
        assert row[0][0] not in rows, row[0]  # row labels are unique
        assert len(row) == len(found[0]["head"]), row
        rows[row[0][0]] = row
    return found[0]["head"], rows


def _distinct(m):
    """The stand-in metrics with a different number in every cell a table shows (the
    fixture repeats values across faults and classifiers)."""
    for obs in m["diagnosis"]["observers"].values():
        acc = obs["baselines"]["cart"]["accuracy"]
        for c in acc:
            acc[c] = round(acc[c] - 0.011, 4)
    for i, name in enumerate(CONTROLLERS):
        for k, f in enumerate(FAULTS):
            a = m["control"]["metrics"][name][f]["at_fault_joint"]
            a["max_position_difference_rad"] = 1e-4 * (5 - i) + 1e-5 * (k + 1)
            a["rms_position_difference_rad"] = a["max_position_difference_rad"] / 4
        m["control"]["metrics"][name]["normal"]["at_fault_joint"]["chattering_index"] = \
            0.01 * (i + 1)
    return m


def test_self_contained(metrics, figure_files):
    doc = report_html.render(metrics, figure_files)
    assert doc.startswith("<!DOCTYPE html>")
    assert "<script" not in doc
    # no external resource: every src/href is a data: URI or an in-page anchor
    for attr in re.findall(r'(?:src|href)="([^"]*)"', doc):
        assert attr.startswith(("data:", "#")), attr
    assert "http://" not in doc and "https://" not in doc


def test_every_figure_embedded_as_png(metrics, figure_files):
    doc = report_html.render(metrics, figure_files)
    uris = re.findall(r'src="data:image/png;base64,([^"]+)"', doc)
    assert len(uris) == len(report_html.FIGURES)
    for u in uris:
        assert base64.b64decode(u).startswith(b"\x89PNG")


def test_missing_figure_and_stage_are_said(metrics, figure_files):
    figs = dict(figure_files)
    figs.pop("fig10_sensor_position_difference.png")
    doc = report_html.render(metrics, figs)
    assert "figure not produced in this run" in doc
    assert "Detection stage: not available in this run" in doc
    assert "stand-in: no detection" in doc


def test_table3_cells_ours_beside_the_paper(metrics, figure_files):
    m = _distinct(metrics)
    head, rows = _table(report_html.render(m, figure_files), "Table 3")
    assert head == ["class",
                    "ANHVSO paper quoted", "ANHVSO ours", "ours - paper",
                    "NHVSO paper quoted", "NHVSO ours", "ours - paper",
                    "HVSO ours",  # not in the paper's Table 3
                    "VSO paper quoted", "VSO ours", "ours - paper"]
    assert list(rows) == list(paper.ROWS)
    # spot values by hand: ANHVSO average 0.885 -> 88.5 beside the paper's 98.7
    assert rows["average"][1:4] == [("98.7", "quoted"), ("88.5", "ours"), ("-10.2", "worse")]
    assert rows["sensor"][4:7] == [("55.2", "quoted"), ("60.0", "ours"), ("+4.8", "better")]
    assert rows["actuator"][7] == ("60.0", "ours")  # HVSO
    obs = m["diagnosis"]["observers"]
    for r in paper.ROWS:
        for n in obs:
            col = head.index(f"{n} ours")
            ours = 100 * obs[n]["accuracy"][r]
            assert rows[r][col] == (f"{ours:.1f}", "ours"), (r, n)
            if n in paper.TABLE3:
                quoted = paper.TABLE3[n][r]
                d = ours - quoted
                assert rows[r][col - 1] == (f"{quoted:.1f}", "quoted"), (r, n)
                assert rows[r][col + 1] == (f"{d:+.1f}", "better" if d >= 0 else "worse")
    # the baselines: one row per observer, SVM beside CART on the same features
    head, rows = _table(report_html.render(m, figure_files), "Baseline classifiers")
    assert head == ["observer", "SVM", "cart"]
    assert list(rows) == ["ANHVSO", "NHVSO", "HVSO", "VSO"]
    assert rows["ANHVSO"][1:] == [("88.5", "ours"), ("87.4", "")]
    for n in obs:
        assert rows[n][1][0] == f"{100 * obs[n]['accuracy']['average']:.1f}"
        assert rows[n][2][0] == f"{100 * obs[n]['baselines']['cart']['accuracy']['average']:.1f}"


def test_table3_linear_and_gaussian_rows_side_by_side(metrics, figure_files):
    """With ``kernels = ["linear", "rbf"]`` each class has a row per kernel, each beside
    the paper; the baseline table gets one SVM column per kernel."""
    import copy
    m = copy.deepcopy(metrics)
    diag = m["diagnosis"]
    diag["kernels"] = ["linear", "rbf"]
    for obs in diag["observers"].values():
        rbf = {c: round(min(1.0, a + 0.05), 4) for c, a in obs["accuracy"].items()}
        obs["kernels"] = {"linear": {"accuracy": obs["accuracy"]}, "rbf": {"accuracy": rbf}}
    p = _Tables()
    p.feed(report_html.render(m, figure_files))
    (t3,) = [t for t in p.tables if (t["heading"] or "").startswith("Table 3")]
    assert t3["head"][:3] == ["class", "kernel", "ANHVSO paper quoted"]
    labels = [(r[0][0], r[1][0]) for r in t3["rows"]]
    assert labels == [(c, k) for c in paper.ROWS for k in ("linear", "rbf")]
    for row in t3["rows"]:
        c, k = row[0][0], row[1][0]
        ours = 100 * diag["observers"]["ANHVSO"]["kernels"][k]["accuracy"][c]
        quoted = paper.TABLE3["ANHVSO"][c]
        assert row[2:5] == [(f"{quoted:.1f}", "quoted"), (f"{ours:.1f}", "ours"),
                            (f"{ours - quoted:+.1f}", "better" if ours >= quoted else "worse")]
    head, rows = _table(report_html.render(m, figure_files), "Baseline classifiers")
    assert head == ["observer", "SVM (linear)", "SVM (rbf)", "cart"]
    rbf = diag["observers"]["NHVSO"]["kernels"]["rbf"]["accuracy"]["average"]
    assert rows["NHVSO"][2] == (f"{100 * rbf:.1f}", "ours")


@pytest.mark.parametrize("best", ["ANHVSO", "HVSO"])
def test_table4_cells_best_observer_beside_the_literature(metrics, figure_files, best):
    obs = metrics["diagnosis"]["observers"]
    if best == "HVSO":
        obs["HVSO"]["accuracy"] = {c: 0.999 for c in paper.ROWS}
    head, rows = _table(report_html.render(metrics, figure_files), "Table 4")
    lit = ["ALFPIDO", "FALFEFLO", "ALFEPIO", "FPIFLO", "ALEPIO"]
    assert head == ["class", f"ours: SVM + {best}", "paper: SVM + ANHVSO quoted"] + \
        [f"{n} quoted" for n in lit]
    assert list(rows) == list(paper.ROWS)
    # the literature averages of the paper's Table 4, by hand
    assert [c[0] for c in rows["average"][3:]] == ["85.5", "93.2", "90.9", "85.6", "83.1"]
    assert rows["sensor"][3] == ("73.8", "quoted")  # ALFPIDO
    assert rows["average"][2] == ("98.7", "quoted")
    for r in paper.ROWS:
        assert rows[r][1] == (f"{100 * obs[best]['accuracy'][r]:.1f}", "ours"), r
        assert rows[r][2] == (f"{paper.TABLE3['ANHVSO'][r]:.1f}", "quoted"), r
        for k, n in enumerate(lit):
            assert rows[r][3 + k] == (f"{paper.TABLE4[n][r]:.1f}", "quoted"), (r, n)


def test_ftc_table_cells_per_controller_and_fault(metrics, figure_files):
    m = _distinct(metrics)
    head, rows = _table(report_html.render(m, figure_files), "Fault-tolerant control")
    assert head == ["controller"] + [f"{f} {s}" for f in FAULTS for s in ("max", "RMS")] + \
        ["chattering index (normal run)"]
    assert list(rows) == ["paper, AMFBVSC quoted", *CONTROLLERS]
    # the paper's "about" values of Figs. 9-11, 1e-3 rad
    assert rows["paper, AMFBVSC quoted"] == [
        ("paper, AMFBVSC quoted", "l quoted"), ("0.20", "quoted"), ("-", "quoted"),
        ("1.00", "quoted"), ("-", "quoted"), ("0.25", "quoted"), ("-", "quoted"),
        ("-", "quoted")]
    # by hand: BVSC, sensor fault: max 1e-4 * 4 + 2e-5 = 0.42e-3 rad, RMS a quarter
    assert rows["BVSC"][3:5] == [("0.420", "ours"), ("0.105", "")]
    for i, name in enumerate(CONTROLLERS):
        for k, f in enumerate(FAULTS):
            a = m["control"]["metrics"][name][f]["at_fault_joint"]
            assert rows[name][1 + 2 * k] == (f"{1e3 * a['max_position_difference_rad']:.3f}",
                                             "ours"), (name, f)
            assert rows[name][2 + 2 * k] == (f"{1e3 * a['rms_position_difference_rad']:.3f}",
                                             ""), (name, f)
        assert rows[name][-1] == (f"{0.01 * (i + 1):.3f}", "")


def test_text_is_escaped(metrics, figure_files):
    metrics["differences"] = ["a <b>bold</b> & claim"]
    doc = report_html.render(metrics, figure_files)
    assert "a &lt;b&gt;bold&lt;/b&gt; &amp; claim" in doc


def test_detection_table_when_present(make_metrics, figure_files):
    m = make_metrics(detection=True)
    for k, f in enumerate(FAULTS):  # a different number in every cell
        e = m["detection"]["per_class"][f]
        e.update(runs=k + 1, detection_rate=1.0 - 0.1 * k,
                 detection_delay_median_s=0.0425 + 0.001 * k, detection_delay_max_s=0.05 + 0.002 * k,
                 false_alarm_fraction_before_onset=0.01 * k, isolation_accuracy=0.9 - 0.1 * k,
                 magnitude_error_mean_Nm=-0.01 * (k + 1),
                 magnitude_abs_error_bias_corrected_mean_Nm=0.02 * (k + 1))
        m["detection"]["roc"][f]["auc"] = 0.99 - 0.01 * k
    doc = report_html.render(m, figure_files)
    assert "not available" not in doc.split("Beyond the paper")[1].split("<h2>")[0]
    head, rows = _table(doc, "Beyond the paper")
    assert head == ["fault class", "runs", "detected [%]", "delay median [ms]", "delay max [ms]",
                    "false alarms before onset [%]", "isolation accuracy [%]",
                    "magnitude error [N m]", "bias-corrected |error| [N m]", "ROC AUC"]
    assert list(rows) == list(FAULTS)
    # by hand: delays in ms, rates in %, AUC to 3 decimals
    assert [c[0] for c in rows["actuator"]] == [
        "actuator", "1", "100.0", "42.5", "50.0", "0.0", "90.0", "-0.01", "0.02", "0.990"]
    assert [c[0] for c in rows["actuator-sensor"]] == [
        "actuator-sensor", "3", "80.0", "44.5", "54.0", "2.0", "70.0", "-0.03", "0.06", "0.970"]
    assert [c[1] for c in rows["sensor"]] == [
        "l", "", "ours", "ours", "", "", "ours", "", "ours", ""]


def test_classical_row_confound_and_observer_quality(metrics, figure_files):
    """The classical baseline's own row beside the best SVM, the verdict, the confound,
    and the quality measures per observer and joint."""
    d = metrics["diagnosis"]
    d["classical"] = {"accuracy": {"normal": 0.97, "actuator": 0.31, "sensor": 0.88,
                                   "actuator-sensor": 0.12, "average": 0.57},
                      "confusion": [[1] * 4] * 4, "quantile": 0.999,
                      "settings": {"gain_per_s": 25.0, "velocity_cutoff_hz": 10.0,
                                   "network": True}}
    d["confound"] = {"time_only_accuracy": 0.263}
    for i, o in enumerate(d["observers"].values()):
        o["quality"] = {"fault_free_torque_rms_Nm": [0.1 * (i + 1)] * 6,
                        "actuator_detection_delay_s": [0.05, None, 0.07, 0.08, 0.09, 0.1]}
    doc = report_html.render(metrics, figure_files)
    head, rows = _table(doc, "The classical baseline")
    assert head == ["method"] + list(paper.ROWS)
    assert rows["classical: momentum residual + thresholds"][1:] == [
        ("97.0", "ours"), ("31.0", "ours"), ("88.0", "ours"), ("12.0", "ours"), ("57.0", "ours")]
    assert rows["SVM + ANHVSO (best observer)"][-1] == ("88.5", "ours")
    assert "The best SVM beats the rules (+31.5 points average)" in doc
    assert "scores 26.3 % average" in doc
    p = _Tables()
    p.feed(doc)
    t = next(t for t in p.tables if t["heading"] == "Observer quality per joint")
    assert t["head"] == ["observer", "measure"] + [f"joint {j}" for j in range(1, 7)]
    cells = {(r[0][0], r[1][0]): [c[0] for c in r[2:]] for r in t["rows"]}
    assert cells[("VSO", "fault_free_torque_rms_Nm")] == ["0.1"] * 6
    assert cells[("ANHVSO", "actuator_detection_delay_s")][:2] == ["0.05", "-"]
    d["classical"]["accuracy"]["average"] = 0.95
    assert "does not beat the rules" in report_html.render(metrics, figure_files)
