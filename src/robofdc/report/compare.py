"""Our numbers against the paper's: the comparison block, its differences, a summary.

Works on the metrics dictionary of ``robofdc reproduce`` (see
:func:`robofdc.experiments.reproduce.reproduce`) and the quoted values of
:mod:`robofdc.report.paper` only; every statement is derived from them, none is
written in advance.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robofdc.report import paper

#: Tolerance (percentage points) beyond which an accuracy is listed as a difference.
ACCURACY_TOLERANCE_PP = 2.0
#: Factor beyond which an FTC deviation is listed as a difference from the paper's.
FTC_TOLERANCE_FACTOR = 2.0


def compare_with_paper(metrics: Mapping[str, Any]) -> tuple[dict, list[str]]:
    """Our numbers against the quoted ones: a comparison block and plain-text differences.

    Every statement is derived from ``metrics`` (the stage results) and the quoted
    values of :mod:`robofdc.report.paper`; none is written in advance.

    Returns
    -------
    comparison : dict
        ``table3`` (observer -> class -> {paper, ours, delta} in %), ``ftc`` (fault ->
        controller -> max deviation, rad, and the paper's value) and ``ftc_order``.
    differences : list of str
    """
    comp: dict[str, Any] = {}
    diffs: list[str] = []
    diag = metrics.get("diagnosis")
    stages = metrics.get("stages", {})
    for name, st in stages.items():
        if st.get("status") != "ok":
            diffs.append(f"Stage '{name}' is {st.get('status')}: {st.get('reason', '')}; "
                         "its part of the comparison is absent from this report.")
    if diag:
        plan = metrics.get("plan", {})
        ds = diag.get("dataset", {})
        if diag.get("samples") != 2_000_000:
            diffs.append(f"Data-set size: {diag.get('samples')} samples "
                         f"({ds.get('train_samples')} train / {ds.get('test_samples')} test) "
                         f"at the '{plan.get('name')}' scale, against the paper's 2,000,000 "
                         "(1,500,000 / 500,000); run --scale paper for the paper's size.")
        if diag.get("split") == "run":
            diffs.append("Split: Table 3 here is split by run (no run in both train and test: "
                         f"{ds.get('runs_in_both')} shared runs); the paper's random split of "
                         "overlapping windows puts neighbouring windows of one run on both "
                         "sides, which inflates test accuracy.")
        if ds.get("labels") == "onset":
            diffs.append("Labels: a fault-class sample is a window that holds the fault's "
                         f"onset (at least {ds.get('min_fault_ticks')} faulty ticks of "
                         f"{ds.get('window_ticks')}); the paper does not say which windows it "
                         "labelled. A constant sensor offset is observable only at its onset, "
                         "so later windows are left out (labels = \"post-onset\" keeps them).")
        obs = diag.get("observers", {})
        t3: dict[str, Any] = {}
        for n, ref in paper.TABLE3.items():
            if n not in obs:
                continue
            t3[n] = {}
            for r in paper.ROWS:
                acc = obs[n]["accuracy"].get(r)
                ours = float("nan") if acc is None else 100.0 * acc
                t3[n][r] = {"paper": ref[r], "ours": ours, "delta": ours - ref[r]}
            d = t3[n]["average"]["delta"]
            if abs(d) > ACCURACY_TOLERANCE_PP:  # False for NaN (a class without samples)
                worst = max(paper.ROWS[:4], key=lambda r: np.nan_to_num(abs(t3[n][r]["delta"])))
                diffs.append(f"Table 3, SVM + {n}: average {t3[n]['average']['ours']:.1f} % vs "
                             f"the paper's {ref['average']:.1f} % ({d:+.1f} points); largest "
                             f"gap on the {worst} class ({t3[n][worst]['ours']:.1f} % vs "
                             f"{ref[worst]:.1f} %).")
            if not obs[n].get("svm_converged", True):
                diffs.append(f"The SVM of {n} did not converge (solver iteration limit); "
                             "its accuracy may be below what the features allow.")
        comp["table3"] = t3
        if len(t3) >= 2:
            ours_rank = sorted(t3, key=lambda n: -t3[n]["average"]["ours"])
            paper_rank = sorted(t3, key=lambda n: -t3[n]["average"]["paper"])
            comp["table3_ranking"] = {"ours": ours_rank, "paper": paper_rank}
            if ours_rank != paper_rank:
                diffs.append("Observer ranking by average accuracy: ours "
                             f"{' > '.join(ours_rank)}, the paper's {' > '.join(paper_rank)}.")
        alt = metrics.get("diagnosis_other_split") or {}
        if alt.get("observers") and "ANHVSO" in alt["observers"] and "ANHVSO" in obs:
            a_alt = 100.0 * alt["observers"]["ANHVSO"]["accuracy"]["average"]
            a_main = 100.0 * obs["ANHVSO"]["accuracy"]["average"]
            comp["split_effect_anhvso_pp"] = a_alt - a_main
            diffs.append(f"Split effect, SVM + ANHVSO: {a_main:.1f} % split by "
                         f"{diag.get('split')}, {a_alt:.1f} % split {alt.get('split')} "
                         f"({a_alt - a_main:+.1f} points) on the same data set.")
        cl = diag.get("classical")
        if cl and obs:
            best = max(obs, key=lambda n: obs[n]["accuracy"]["average"])
            b, c = 100.0 * obs[best]["accuracy"]["average"], 100.0 * cl["accuracy"]["average"]
            comp["svm_minus_classical_pp"] = b - c
            diffs.append(f"Classical baseline (beyond the paper): thresholds on the "
                         f"generalized-momentum residual score {c:.1f} % average; the best "
                         f"SVM (+ {best}) {b:.1f} %: the SVM "
                         f"{'beats' if b > c else 'does not beat'} the rules here.")
        tc = (diag.get("confound") or {}).get("time_only_accuracy")
        if tc is not None and tc > 0.35:
            diffs.append(f"Confound: the window's start time alone scores {100 * tc:.1f} % "
                         "average (chance 25 %).")
    ctl = metrics.get("control")
    if ctl:
        m = ctl["metrics"]
        ftc: dict[str, Any] = {}
        order: dict[str, Any] = {}
        for f, ref in paper.FTC_DEVIATION_RAD.items():
            per = {n: m[n][f]["at_fault_joint"]["max_position_difference_rad"]
                   for n in m if f in m[n]}
            if not per:
                continue
            ftc[f] = {"paper_AMFBVSC_rad": ref, "ours_max_rad": per}
            if "AMFBVSC" in per:
                ratio = per["AMFBVSC"] / ref
                ftc[f]["ratio_ours_to_paper"] = ratio
                if not (1 / FTC_TOLERANCE_FACTOR <= ratio <= FTC_TOLERANCE_FACTOR):
                    diffs.append(f"Fig. {paper.FTC_FIGURE[f]} ({f} fault): AMFBVSC max deviation "
                                 f"{1e3 * per['AMFBVSC']:.3f}e-3 rad vs the paper's about "
                                 f"{1e3 * ref:.2f}e-3 rad ({ratio:.2g} x).")
            shown = [c for c in paper.FTC_ORDER_CLAIM if c in per]
            if len(shown) >= 2:
                ours = sorted(shown, key=lambda c: per[c])
                holds = ours == list(shown)
                order[f] = {"order_ours": ours, "claim_holds": holds}
                if not holds:
                    diffs.append(f"Fig. {paper.FTC_FIGURE[f]} ({f} fault): the paper has "
                                 f"{' < '.join(shown)} by deviation; ours is "
                                 f"{' < '.join(ours)} ("
                                 + ", ".join(f"{c} {1e3 * per[c]:.3f}e-3 rad" for c in ours) + ").")
            bad_runs = [n for n in m if f in m[n] and not m[n][f].get("finite", True)]
            if bad_runs:
                diffs.append(f"{f} fault: non-finite states with {', '.join(bad_runs)}.")
        comp["ftc"] = ftc
        comp["ftc_order"] = order
        obs_note = ctl.get("meta", {}).get("observer", "")
        if "no torque network" in obs_note:
            diffs.append("Control: the ANHVSO in the loop ran without the trained torque "
                         "network (the diagnosis stage did not provide one).")
    det = metrics.get("detection") or {}
    fa = (det.get("normal") or {}).get("false_alarm_fraction")
    q = (det.get("settings") or {}).get("quantile")
    if fa is not None and q is not None and fa > 10 * (1 - q):
        comp["detection_calibration_ok"] = False
        diffs.append(f"Detection (beyond the paper): fault-free test windows alarm {100 * fa:.1f} % "
                     f"of the time against the {100 * (1 - q):.2g} % the threshold was calibrated "
                     f"for on {det['settings'].get('calibration_runs')} fault-free runs: the "
                     "calibration does not cover the run-to-run variation of the residual "
                     "energies, so the detection rates and delays at this threshold are not "
                     "meaningful; the ROC AUC does not depend on the threshold.")
    for stage in ("diagnosis", "control", "detection"):
        notes = (metrics.get(stage) or {}).get("notes")
        if isinstance(notes, str):
            notes = [notes]
        for note in notes or []:
            diffs.append(f"{stage}: {note}")
    return comp, diffs



def summary_table(metrics: Mapping[str, Any]) -> str:
    """Plain-text summary of a :func:`~robofdc.experiments.reproduce.reproduce` result
    (the CLI prints it)."""
    lines = [f"robofdc reproduce: {metrics.get('scale')} scale, seed {metrics.get('seed')}"]
    info = metrics.get("run_info", {})
    st = metrics.get("stages", {})
    lines.append("stages: " + ", ".join(
        f"{n} {s.get('status')} ({info.get('stage_wall_s', {}).get(n, float('nan')):.1f} s)"
        for n, s in st.items()))
    diag = metrics.get("diagnosis")
    if diag:
        lines.append(f"Table 3, SVM accuracy %, split by {diag.get('split')} "
                     f"({diag.get('samples')} samples): ours / paper")
        obs = diag["observers"]
        names = [n for n in ("ANHVSO", "NHVSO", "HVSO", "VSO") if n in obs]
        lines.append(f"  {'class':<16}" + "".join(f"{n:>16}" for n in names))
        for r in paper.ROWS:
            cells = []
            for n in names:
                acc = obs[n]["accuracy"].get(r)
                ours = float("nan") if acc is None else 100 * acc
                ref = paper.TABLE3.get(n, {}).get(r)
                cells.append(f"{ours:>8.1f} / {'-' if ref is None else f'{ref:.1f}':>5}")
            lines.append(f"  {r:<16}" + "".join(f"{c:>16}" for c in cells))
        cl = diag.get("classical")
        if cl:
            lines.append(f"  {'classical':<16}" + ", ".join(
                f"{r} {100 * cl['accuracy'][r]:.1f}" for r in paper.ROWS))
    ctl = metrics.get("control")
    if ctl:
        m = ctl["metrics"]
        faults = list(paper.FTC_DEVIATION_RAD)
        lines.append("FTC max |q_faulty - q_normal| on the faulty joint, 1e-3 rad "
                     "(paper, AMFBVSC: " + ", ".join(
                         f"{f} {1e3 * v:.2f}" for f, v in paper.FTC_DEVIATION_RAD.items()) + ")")
        lines.append(f"  {'controller':<10}" + "".join(f"{f:>17}" for f in faults))
        for n in m:
            lines.append(f"  {n:<10}" + "".join(
                f"{1e3 * m[n][f]['at_fault_joint']['max_position_difference_rad']:>17.3f}"
                if f in m[n] else f"{'-':>17}" for f in faults))
    for n, s in st.items():
        if s.get("status") != "ok":
            lines.append(f"MISSING/FAILED stage {n}: {s.get('reason', '')}")
    lines.append(f"total {info.get('total_wall_s', float('nan')):.1f} s, peak RSS "
                 f"{info.get('peak_rss_mib', float('nan')):.0f} MiB")
    return "\n".join(lines)
