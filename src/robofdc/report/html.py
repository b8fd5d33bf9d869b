"""Self-contained HTML report of a reproduction run.

One file, no network: figures are embedded as base64 PNG ``data:`` URIs, the style is
an inline ``<style>`` block, there is no script. Every number shown comes from the
metrics dictionary :func:`robofdc.experiments.reproduce.reproduce` writes to
``metrics.json``; the paper's numbers come from :mod:`robofdc.report.paper` and are
shown in cells marked *quoted*.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from robofdc.report import control_campaign, paper
from robofdc.report.markup import escape as _e
from robofdc.report.markup import num as _num
from robofdc.report.markup import pct as _pct
from robofdc.report.markup import table as _table
from robofdc.report.markup import td as _td

#: The report's figures in display order: ``(file name, caption)``.
FIGURES: tuple[tuple[str, str], ...] = (
    ("fig02_normal_vs_faulty.png", "Fig. 2: joint position and torque, normal vs actuator fault"),
    ("fig03_residuals_VSO.png", "Fig. 3: VSO position and torque residuals"),
    ("fig04_residuals_NHVSO.png", "Fig. 4: NHVSO position and torque residuals"),
    ("fig05_residuals_ANHVSO.png", "Fig. 5: ANHVSO position and torque residuals"),
    ("extra_residuals_HVSO.png", "Beside Figs. 3-5: HVSO residuals (no counterpart in the paper)"),
    ("fig06_residual_energies.png", "Fig. 6: residual energies per class"),
    ("fig07_confusion_matrices.png", "Fig. 7: confusion matrices of the SVM per observer"),
    ("extra_observer_quality.png", "Beside Table 3: observer quality per joint (fault-free "
     "residual rms, fault-estimate error, detection delay, sensor-onset peak over the noise)"),
    ("extra_detectability.png", "Beside Table 3: detectability, the share of actuator-fault "
     "onset windows the trained SVM calls actuator, per joint and fault size"),
    ("fig08_position_tracking.png", "Fig. 8: position tracking of the FTC controllers"),
    ("fig09_actuator_position_difference.png", "Fig. 9: actuator fault, faulty - normal position"),
    ("fig10_sensor_position_difference.png", "Fig. 10: sensor fault, faulty - normal position"),
    ("fig11_actuator-sensor_position_difference.png",
     "Fig. 11: actuator-sensor fault, faulty - normal position"),
)

CLASSES: tuple[str, ...] = ("normal", "actuator", "sensor", "actuator-sensor")

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0 auto;
max-width:1180px;padding:0 1.2em 3em;color:#1d1d1f;line-height:1.45}
h1{font-size:1.6em;margin-top:1.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:2em}h3{margin-top:1.4em}
table{border-collapse:collapse;margin:.6em 0 1em;font-size:.92em}
th,td{border:1px solid #c8c8c8;padding:.25em .6em;text-align:right}
th{background:#f1f3f5}td.l,th.l{text-align:left}
td.quoted,th.quoted{background:#fff6df;font-style:italic}
td.ours{background:#eaf4ff;font-weight:600}
td.worse{color:#a40000}td.better{color:#006400}
.badge{display:inline-block;font-size:.75em;padding:.05em .45em;border-radius:.6em;
background:#fff0c2;border:1px solid #e0c060;font-style:normal;font-weight:normal}
.missing{background:#fdecea;border-left:4px solid #c62828;padding:.5em .9em;margin:.6em 0}
.note{background:#f6f8fa;border-left:4px solid #8a8a8a;padding:.5em .9em;margin:.6em 0}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444}
pre{background:#f6f8fa;padding:.7em;overflow-x:auto;font-size:.85em}
ul.diff li{margin:.25em 0}
"""


def _missing(stage: Mapping[str, Any] | None, what: str) -> str:
    reason = (stage or {}).get("reason", "the stage did not run")
    return (f'<div class="missing"><b>{_e(what)}: not available in this run.</b> '
            f"{_e(reason)}</div>")


def _stage_ok(metrics: Mapping[str, Any], name: str) -> bool:
    return metrics.get("stages", {}).get(name, {}).get("status") == "ok"


# --- sections ---------------------------------------------------------------------------

def _section_table3(metrics: Mapping[str, Any]) -> str:
    diag = metrics.get("diagnosis")
    if not _stage_ok(metrics, "diagnosis") or not diag:
        return "<h2>Table 3: SVM accuracy per class</h2>" + _missing(
            metrics.get("stages", {}).get("diagnosis"), "Diagnosis stage")
    obs = diag["observers"]
    names = [n for n in ("ANHVSO", "NHVSO", "HVSO", "VSO") if n in obs]
    names += [n for n in obs if n not in names]
    # several kernels: one row per class and kernel, each beside the paper
    kernels = list(diag.get("kernels") or [diag.get("kernel")])
    several = len(kernels) > 1
    head = ['class'] + (["kernel"] if several else [])
    cls = ["l"] + (["l"] if several else [])
    for n in names:
        if n in paper.TABLE3:
            head += [f'{_e(n)} paper <span class="badge">quoted</span>', f"{_e(n)} ours",
                     "ours - paper"]
            cls += ["quoted", "", ""]
        else:
            head += [f"{_e(n)} ours"]
            cls += [""]
    rows = []
    for r in paper.ROWS:
        for k in kernels:
            row = [_td(_e(r), "l")] + ([_td(_e(k), "l")] if several else [])
            for n in names:
                acc = obs[n]["kernels"][k]["accuracy"] if several else obs[n]["accuracy"]
                ours = acc.get(r)
                if n in paper.TABLE3:
                    p = paper.TABLE3[n][r]
                    d = 100.0 * ours - p if ours is not None else None
                    row += [_td(f"{p:.1f}", "quoted"), _td(_pct(ours), "ours"),
                            _td("-" if d is None else f"{d:+.1f}",
                                "" if d is None else ("better" if d >= 0 else "worse"))]
                else:
                    row += [_td(_pct(ours), "ours")]
            rows.append(row)
    ds = diag.get("dataset", {})
    what = (f"SVM kernels <b>{_e(', '.join(kernels))}</b> (one row each; rbf: the Gaussian "
            "kernel, Nystroem-approximated)" if several
            else f"SVM kernel <b>{_e(diag.get('kernel'))}</b>")
    cap = (f"<p>{what}, split by <b>{_e(diag.get('split'))}</b>"
           f", {_e(diag.get('samples'))} samples ({_e(ds.get('train_samples'))} train / "
           f"{_e(ds.get('test_samples'))} test, {_e(ds.get('runs'))} simulated runs, "
           f"{_e(ds.get('runs_in_both'))} runs in both sets; fault windows labelled "
           f"<b>{_e(ds.get('labels', 'post-onset'))}</b>). Accuracy in %; the paper used "
           "2,000,000 samples (1,500,000 train / 500,000 test).</p>")
    out = "<h2>Table 3: SVM accuracy per class, ours beside the paper's</h2>" + cap
    out += _table(head, rows, cls)
    alt = metrics.get("diagnosis_other_split")
    if alt and alt.get("observers"):
        out += (f"<h3>Same data set, {_e(alt.get('split'))} split</h3><p>The "
                f"{_e(alt.get('split'))} split puts overlapping windows of one run on both "
                "sides (the paper's split); the split by run does not.</p>")
        head2 = ["class"] + [f"{_e(n)} ours" for n in names if n in alt["observers"]]
        rows2 = [[_td(_e(r), "l")] + [_td(_pct(alt["observers"][n]["accuracy"].get(r)), "ours")
                                      for n in names if n in alt["observers"]]
                 for r in paper.ROWS]
        out += _table(head2, rows2, ["l"])
    # baselines
    bl_names = sorted({b for n in names for b in obs[n].get("baselines", {})})
    if bl_names:
        head3 = (["observer"] + ([f"SVM ({_e(k)})" for k in kernels] if several else ["SVM"])
                 + [_e(b) for b in bl_names])
        rows3 = []
        for n in names:
            bl = obs[n].get("baselines", {})
            svm = ([obs[n]["kernels"][k]["accuracy"]["average"] for k in kernels] if several
                   else [obs[n]["accuracy"]["average"]])
            rows3.append([_td(_e(n), "l")] + [_td(_pct(a), "ours") for a in svm] +
                         [_td(_pct(bl[b]["accuracy"]["average"]) if b in bl else "-")
                          for b in bl_names])
        out += ("<h3>Baseline classifiers on the same features (average accuracy, %)</h3>"
                "<p>k-NN, CART and a multilayer perceptron, the alternatives the paper names; "
                "trained on a stratified subset of the training set "
                f"({_e(next(iter(obs[names[0]].get('baselines', {}).values()), {}).get('train_samples', '-'))}"
                " samples).</p>")
        out += _table(head3, rows3, ["l"])
    return (out + _section_observable(diag, names) + _section_classical(diag, names)
            + _section_quality(diag, names))


def _section_observable(diag: Mapping[str, Any], names: Sequence[str]) -> str:
    """Table 3 on the observable windows (with the coverage), and the recall of each
    fault class by faulty joint: what each observer can detect on which joint."""
    cov, obs = diag.get("observable"), diag["observers"]
    shown = [n for n in names if "accuracy_observable" in obs[n]]
    if not cov or not shown:
        return ""
    rows = [[_td(_e(n), "l")] + [_td(_pct(obs[n]["accuracy_observable"].get(r)), "ours")
                                 for r in paper.ROWS] for n in shown]
    cl = diag.get("classical") or {}
    if "accuracy_observable" in cl:
        rows.append([_td("classical rules", "l")] + [
            _td(_pct(cl["accuracy_observable"].get(r)), "ours") for r in paper.ROWS])
    per = cov.get("per_class", {})
    out = ("<h3>Where a fault can be seen: observable windows</h3><p>An actuator(-sensor) "
           "window is observable when its faulty joint slides (plant truth) for at least "
           "min_fault_s of its faulty part; a sensor window when it holds the onset; normal "
           f"windows always. Coverage: <b>{_pct(cov.get('coverage'))} %</b> of the fault "
           f"windows ({', '.join(f'{_e(c)} {_pct(v)} %' for c, v in per.items())}); "
           f"test set {_pct(cov.get('test'))} %. First kernel, accuracy in %.</p>")
    out += _table(["column"] + [_e(r) for r in paper.ROWS], rows, ["l"])
    byj = [n for n in shown if "recall_by_joint" in obs[n]]
    if byj:
        nj = len(obs[byj[0]]["recall_by_joint"]["actuator"])
        head = ["column", "fault class"] + [f"joint {j}" for j in range(1, nj + 1)]
        rows = [[_td(_e(n), "l"), _td(_e(c), "l")] + [_td(_pct(v), "ours") for v in vals]
                for n in byj for c, vals in obs[n]["recall_by_joint"].items()]
        out += ("<p>Recall of each fault class by faulty joint (all test windows, %): "
                "which joint's faults each observer sees.</p>" + _table(head, rows, ["l", "l"]))
    return out


def _section_classical(diag: Mapping[str, Any], names: Sequence[str]) -> str:
    """The classical rule baseline's row beside the best SVM, and the time-only confound."""
    cl, conf = diag.get("classical"), diag.get("confound")
    if not cl and not conf:
        return ""
    obs = diag["observers"]
    best = max(names, key=lambda n: obs[n]["accuracy"]["average"])
    rows = []
    if cl:
        st = cl.get("settings", {})
        rows.append([_td("classical: momentum residual + thresholds", "l")] +
                    [_td(_pct(cl["accuracy"].get(r)), "ours") for r in paper.ROWS])
    rows.append([_td(f"SVM + {_e(best)} (best observer)", "l")] +
                [_td(_pct(obs[best]["accuracy"].get(r)), "ours") for r in paper.ROWS])
    out = ("<h3>The classical baseline</h3><p>What practitioners use: the generalized-momentum "
           "residual (De Luca &amp; Mattone 2003) on the nominal model"
           + (" with the torque network" if cl and st.get("network") else "")
           + (f", K = {_num(st.get('gain_per_s'))} 1/s, velocity from the measurement "
              f"(low-pass {_num(st.get('velocity_cutoff_hz'))} Hz)" if cl else "")
           + "; thresholds per joint at the "
           + (f"{_e(cl.get('quantile'))} quantile" if cl else "-")
           + " of the fault-free windows of the training runs; rule: persistent torque "
             "residual = actuator, position step = sensor, both = actuator-sensor. Same test "
             "windows as the SVMs.</p>")
    out += _table(["method"] + [_e(r) for r in paper.ROWS], rows, ["l"])
    if cl:
        d = 100.0 * (obs[best]["accuracy"]["average"] - cl["accuracy"]["average"])
        out += (f"<p>The best SVM {'beats' if d > 0 else 'does not beat'} the rules "
                f"({d:+.1f} points average).</p>")
    if conf:
        out += (f'<p class="note">Confound: a classifier that sees only the window\'s start time '
                f"scores {_pct(conf.get('time_only_accuracy'))} % average on the same split "
                "(chance 25 %).</p>")
    return out


def _section_quality(diag: Mapping[str, Any], names: Sequence[str]) -> str:
    """Observer quality per joint (``observers.<NAME>.quality``), one row per measure."""
    obs = diag["observers"]
    have = [n for n in names if obs[n].get("quality")]
    if not have:
        return ""
    keys = list(obs[have[0]]["quality"])
    n = len(obs[have[0]]["quality"][keys[0]])
    rows = [[_td(_e(name), "l"), _td(_e(k), "l")] +
            [_td(_num(v, ".3g")) for v in obs[name]["quality"][k]]
            for name in have for k in keys]
    return ("<h3>Observer quality per joint</h3><p>On quality runs beside the data set "
            "(fault-free, and one actuator and one sensor fault per joint at the "
            "<code>[fault]</code> magnitudes); the unit is in the measure's name; "
            "'-': not reached. These say why the table above comes out as it does.</p>"
            + _table(["observer", "measure"] + [f"joint {j + 1}" for j in range(n)], rows,
                     ["l", "l"]))


def _section_table4(metrics: Mapping[str, Any]) -> str:
    out = ("<h2>Table 4: our best observer beside the literature</h2>"
           '<p>The literature columns are <span class="badge">quoted</span> from the paper\'s '
           "Table 4: values of other publications on other set-ups, not re-run by the paper "
           "or by us. They are not a like-for-like comparison.</p>")
    diag = metrics.get("diagnosis")
    if not _stage_ok(metrics, "diagnosis") or not diag:
        return out + _missing(metrics.get("stages", {}).get("diagnosis"), "Diagnosis stage")
    obs = diag["observers"]
    best = max(obs, key=lambda n: obs[n]["accuracy"]["average"])
    lit = list(paper.TABLE4)
    head = ["class", f"ours: SVM + {_e(best)}",
            'paper: SVM + ANHVSO <span class="badge">quoted</span>'] + \
        [f'{_e(n)} <span class="badge">quoted</span>' for n in lit]
    cls = ["l", "", "quoted"] + ["quoted"] * len(lit)
    rows = []
    for r in paper.ROWS:
        rows.append([_td(_e(r), "l"), _td(_pct(obs[best]["accuracy"].get(r)), "ours"),
                     _td(f"{paper.TABLE3['ANHVSO'][r]:.1f}", "quoted")] +
                    [_td(f"{paper.TABLE4[n][r]:.1f}", "quoted") for n in lit])
    legend = "".join(f"<li><b>{_e(k)}</b>: {_e(v)}</li>" for k, v in paper.TABLE4_NAMES.items())
    return out + _table(head, rows, cls) + f"<ul>{legend}</ul>"


def _section_ftc(metrics: Mapping[str, Any]) -> str:
    out = "<h2>Fault-tolerant control: Figs. 9-11, ours beside the paper's</h2>"
    ctl = metrics.get("control")
    if not _stage_ok(metrics, "control") or not ctl:
        return out + _missing(metrics.get("stages", {}).get("control"), "Control stage")
    meta = ctl.get("meta", {})
    m = ctl["metrics"]
    faults = [f for f in paper.FTC_DEVIATION_RAD if f in meta.get("conditions", [])]
    names = list(m)
    out += (f"<p>Max and RMS of |q<sub>faulty</sub> - q<sub>normal</sub>| (true position) on "
            f"the faulty joint {_e(meta.get('fault_joints'))} over "
            f"{_e(meta.get('difference_window_s'))} s, in 10<sup>-3</sup> rad; the normal run "
            f"has the same noise realisation. Observer in the loop: {_e(meta.get('observer'))}."
            " The paper gives one \"about\" value per fault for AMFBVSC, read off its figures.</p>")
    head = ["controller"]
    cls = ["l"]
    for f in faults:
        head += [f"{_e(f)} max", f"{_e(f)} RMS"]
        cls += ["", ""]
    head += ["chattering index (normal run)"]
    rows = [[_td('paper, AMFBVSC <span class="badge">quoted</span>', "l quoted")] +
            sum(([_td(f"{1e3 * paper.FTC_DEVIATION_RAD[f]:.2f}", "quoted"), _td("-", "quoted")]
                 for f in faults), []) + [_td("-", "quoted")]]
    for n in names:
        row = [_td(_e(n), "l")]
        for f in faults:
            a = m[n][f]["at_fault_joint"]
            row += [_td(_num(1e3 * a["max_position_difference_rad"], ".3f"), "ours"),
                    _td(_num(1e3 * a["rms_position_difference_rad"], ".3f"))]
        row.append(_td(_num(m[n]["normal"]["at_fault_joint"]["chattering_index"], ".3f")))
        rows.append(row)
    out += _table(head, rows, cls)
    claims = metrics.get("comparison", {}).get("ftc_order", {})
    if claims:
        items = "".join(
            f"<li>{_e(f)}: {_e(' < '.join(c['order_ours']))} by max difference; the paper's "
            f"order AMFBVSC &lt; FBVSC &lt; BVSC {'holds' if c['claim_holds'] else 'does not hold'}"
            "</li>" for f, c in claims.items())
        out += f"<ul>{items}</ul>"
    return out


def _section_detection(metrics: Mapping[str, Any]) -> str:
    out = ("<h2>Beyond the paper: detection delay, false alarms, isolation, fault estimate</h2>"
           "<p>Measures the paper does not report, of the ANHVSO residuals and fault estimate."
           "</p>")
    det = metrics.get("detection")
    if not _stage_ok(metrics, "detection") or not det:
        return out + _missing(metrics.get("stages", {}).get("detection"), "Detection stage")
    per = det.get("per_class")
    if not isinstance(per, Mapping):
        return out + _nested_table(det)
    st = det.get("settings", {})
    out += (f"<p>Observer {_e(det.get('observer'))}; statistic max over the 12 channels of the "
            "window energy over its fault-free median; threshold = the "
            f"{_e(st.get('quantile'))} quantile on {_e(st.get('calibration_runs'))} fault-free "
            f"calibration runs (h = {_num(det.get('threshold'), '.3g')}); windows of "
            f"{_e(st.get('window_ticks'))} ticks every {_e(st.get('hop_ticks'))} ticks; fault "
            f"runs on joints {_e(st.get('fault_joints'))}. Delay = end of the first alarming "
            "window after the onset; the magnitude error is of the mean fault estimate "
            "&Theta;&#770; of the faulty joint after the onset (bias-corrected: minus its "
            "pre-onset mean).</p>")
    roc = det.get("roc", {})
    head = ["fault class", "runs", "detected [%]", "delay median [ms]", "delay max [ms]",
            "false alarms before onset [%]", "isolation accuracy [%]",
            "magnitude error [N m]", "bias-corrected |error| [N m]", "ROC AUC"]
    rows = []
    for k, e in per.items():
        def ms(x):
            return "-" if x is None else f"{1e3 * x:.1f}"
        rows.append([_td(_e(k), "l"), _td(_e(e.get("runs"))), _td(_pct(e.get("detection_rate")), "ours"),
                     _td(ms(e.get("detection_delay_median_s")), "ours"),
                     _td(ms(e.get("detection_delay_max_s"))),
                     _td(_pct(e.get("false_alarm_fraction_before_onset"))),
                     _td(_pct(e.get("isolation_accuracy")), "ours"),
                     _td(_num(e.get("magnitude_error_mean_Nm"), ".3g")),
                     _td(_num(e.get("magnitude_abs_error_bias_corrected_mean_Nm"), ".3g"), "ours"),
                     _td(_num(roc.get(k, {}).get("auc"), ".3f"))])
    out += _table(head, rows, ["l"])
    nrm = det.get("normal", {})
    out += (f"<p>Fault-free test runs: false-alarm fraction of windows "
            f"{_pct(nrm.get('false_alarm_fraction'))} %, "
            f"{_num(nrm.get('false_alarms_per_s'), '.3g')} false alarms per second; "
            f"over all normal windows (fault runs before their onset included) "
            f"{_pct(nrm.get('false_alarm_fraction_all_normal_windows'))} %.</p>")
    return out


def _flatten(d: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if isinstance(d, Mapping):
        out = []
        for k, v in d.items():
            out += _flatten(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(d, list) and len(d) > 12:
        return [(prefix, f"[{len(d)} values]")]
    return [(prefix, d)]


def _nested_table(d: Mapping[str, Any]) -> str:
    rows = []
    for k, v in _flatten(d):
        if isinstance(v, float):
            v = _num(v, ".4g")
        elif isinstance(v, list):
            v = ", ".join(_num(x, ".4g") if isinstance(x, float) else str(x) for x in v)
        rows.append([_td(_e(k), "l"), _td(_e(v), "l")])
    return _table(["measure", "value"], rows, ["l", "l"])


def _section_differences(metrics: Mapping[str, Any]) -> str:
    diffs = metrics.get("differences", [])
    out = "<h2>Where we differ from the paper, and why</h2>"
    if not diffs:
        return out + "<p>No difference beyond the tolerances was found.</p>"
    items = "".join(f"<li>{_e(d)}</li>" for d in diffs)
    return out + f'<ul class="diff">{items}</ul>'


def _section_figures(figures: Mapping[str, Path]) -> str:
    out = ["<h2>Figures</h2>"]
    for name, caption in FIGURES:
        path = figures.get(name)
        if path is None or not Path(path).is_file():
            out.append(f'<div class="missing">{_e(caption)}: figure not produced in this run.</div>')
            continue
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        out.append(f'<figure id="{_e(name)}"><img alt="{_e(caption)}" '
                   f'src="data:image/png;base64,{data}"><figcaption>{_e(caption)} '
                   f"(<code>figures/{_e(name)}</code>)</figcaption></figure>")
    return "".join(out)


def _section_record(metrics: Mapping[str, Any]) -> str:
    info = metrics.get("run_info", {})
    stages = metrics.get("stages", {})
    rows = [[_td(_e(n), "l"), _td(_e(s.get("status")), "l"),
             _td(_num(info.get("stage_wall_s", {}).get(n), ".1f")),
             _td(_e(s.get("reason", "")), "l")] for n, s in stages.items()]
    out = "<h2>Run record</h2>"
    out += _table(["stage", "status", "wall time [s]", "note"], rows, ["l", "l", "", "l"])
    kv = [("scale", metrics.get("scale")), ("seed", metrics.get("seed")),
          ("git commit", info.get("git_commit", "unknown")),
          ("total wall time [s]", _num(info.get("total_wall_s"), ".1f")),
          ("peak RSS [MiB]", _num(info.get("peak_rss_mib"), ".0f")),
          ("started (UTC)", info.get("started_utc")), ("python", info.get("python")),
          ("platform", info.get("platform"))]
    kv += [(f"version: {k}", v) for k, v in info.get("versions", {}).items()]
    out += _table(["item", "value"], [[_td(_e(k), "l"), _td(_e(v), "l")] for k, v in kv],
                  ["l", "l"])
    plan = metrics.get("plan")
    if plan:
        out += "<h3>Scale plan</h3>" + _nested_table(plan)
    out += "<h3>Configuration (config.toml)</h3><pre>" + _e(metrics.get("config_toml", "")) + "</pre>"
    return out


def render(metrics: Mapping[str, Any], figures: Mapping[str, str | Path]) -> str:
    """The report as one HTML document.

    Parameters
    ----------
    metrics : mapping
        The content of ``metrics.json`` (see :func:`robofdc.experiments.reproduce.reproduce`),
        including its ``run_info`` block.
    figures : mapping of str -> path
        Figure file name (as in :data:`FIGURES`) -> PNG file; embedded as base64.

    Returns
    -------
    str
        A complete, self-contained HTML5 document (inline CSS, no script, no external
        resource).
    """
    figures = {k: Path(v) for k, v in figures.items()}
    title = (f"robofdc reproduction report: SVM-based ANHVSO fault diagnosis and "
             f"fault-tolerant control, {metrics.get('robot', 'PUMA 560')} "
             f"({metrics.get('scale')} scale, "
             f"seed {metrics.get('seed')})")
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        # an inline icon keeps browsers from requesting /favicon.ico
        '<link rel="icon" href="data:,">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        "<p>Every number in a white or blue cell was computed by this run "
        "(<code>metrics.json</code>); numbers in yellow cells marked "
        '<span class="badge">quoted</span> are copied from the paper and were not '
        "computed here.</p>",
        _section_differences(metrics), _section_table3(metrics), _section_table4(metrics),
        _section_ftc(metrics), control_campaign.section(metrics, figures),
        _section_detection(metrics), _section_figures(figures),
        _section_record(metrics), "</body></html>",
    ]
    return "\n".join(p for p in parts if p)


def write(path: str | Path, metrics: Mapping[str, Any], figures: Mapping[str, str | Path]) -> Path:
    """Render the report and write it to ``path`` (UTF-8); returns ``path``."""
    path = Path(path)
    path.write_text(render(metrics, figures), encoding="utf-8")
    return path
