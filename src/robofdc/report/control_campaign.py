"""The report's control-campaign section: the order table and the robustness figure.

It appears when the metrics dictionary holds ``control_campaign`` (the content of a
finished control campaign's ``control_campaign_metrics.json``, which ``robofdc
reproduce --control-campaign DIR`` puts there) and shows where ``AMFBVSC < MFBVSC <
FBVSC < BVSC`` holds in the maximum deviation from the fault-free run on the faulty
joint, per fault kind, with the margins of each step, the points where it fails, a
summary per controller and the figure :data:`FIGURE` (given in ``figures``).
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robofdc.report.markup import escape, num, pct, table, td

__all__ = ["FIGURE", "MAX_FAILS", "section"]

#: The campaign's figure, by file name in the report's ``figures`` mapping.
FIGURE = "control_robustness.png"
#: Failing points listed per fault kind (the rest are in the metrics file).
MAX_FAILS = 8


def _range(r: Mapping[str, Any] | None, scale: float = 1.0, fmt: str = ".3g") -> str:
    if not r or r.get("median") is None:
        return "-"
    return (f"{num(scale * r['min'], fmt)} / <b>{num(scale * r['median'], fmt)}</b> / "
            f"{num(scale * r['max'], fmt)}")


def _values(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {num(v, '.3g') if isinstance(v, float) else v}"
                     for k, v in values.items())


def _order_table(doc: Mapping[str, Any]) -> str:
    links = next(iter(doc["order"].values()))["links"]
    head = ["fault", "points", "whole chain holds"] + [
        f"{escape(k['better'])} &lt; {escape(k['worse'])}: share (ties), "
        f"{escape(k['worse'])}/{escape(k['better'])} min / median / max" for k in links]
    rows = []
    for fault, o in doc["order"].items():
        row = [td(escape(fault), "l"), td(str(o["points"])),
               td(f"{o['chain']['holds']} ({pct(o['chain']['share'])} %)", "ours")]
        for k in o["links"]:
            row.append(td(f"{pct(k['share'])} % ({k['ties']}); {_range(k['ratio'])}"))
        rows.append(row)
    return table(head, rows, ["l"])


def _fails(doc: Mapping[str, Any]) -> str:
    out = []
    for fault, o in doc["order"].items():
        fails = o.get("fails", [])
        if not fails:
            continue
        rows = [[td(str(f["point"])), td(escape(_values(f["values"])), "l"),
                 td(escape(", ".join(f["failed"])), "l"),
                 td(escape(" / ".join(num(None if f["deviation_rad"].get(c) is None else
                                          1e3 * f["deviation_rad"][c], ".3g")
                                      for c in doc["chain"])))]
                for f in fails[:MAX_FAILS]]
        more = len(fails) - MAX_FAILS
        out.append(f"<h4>{escape(fault)}: {len(fails)} of {o['points']} points fail</h4>"
                   + table(["point", "swept values", "steps that fail",
                            f"max dev {escape(' / '.join(doc['chain']))} [mrad]"],
                           rows, ["", "l", "l"])
                   + (f"<p>{more} more in <code>control_campaign_metrics.json</code>.</p>"
                      if more > 0 else ""))
    return "".join(out)


def _controllers(doc: Mapping[str, Any]) -> str:
    faults = doc["faults"]
    head = ["controller"] + [f"{escape(f)}: max dev, faulty joint [mrad] min / median / max"
                             for f in faults] + [
        "chattering index (normal), median", "largest |tau| / effort limit", "finite runs"]
    rows = []
    for c, s in doc["controllers_summary"].items():
        rows.append([td(escape(c), "l")] +
                    [td(_range(s[f]["max_dev_fault_joint_rad"], 1e3)) for f in faults] +
                    [td(num((s["normal"]["chattering_fault_joint"] or {}).get("median"), ".3f")),
                     td(num(s["peak_tau_over_limit_max"], ".3f")),
                     td(f"{pct(s['finite_share'])} %")])
    limits = "; ".join(f"{escape(r)}: " + ("none stated by the model" if lim is None else
                                           escape(", ".join(f"{x:g}" for x in lim)) + " N m")
                       for r, lim in doc.get("effort_limit_Nm", {}).items())
    return table(head, rows, ["l"]) + f"<p>Effort limits: {limits}.</p>"


def section(metrics: Mapping[str, Any], figures: Mapping[str, str | Path]) -> str:
    """The section's HTML, or ``""`` when ``metrics`` holds no ``control_campaign``."""
    doc = metrics.get("control_campaign")
    if not doc:
        return ""
    out = ("<h2>Control campaign: where does adaptation help?</h2>"
           f"<p>{doc['points']} design points ({escape(doc['design'])} design, "
           f"{doc['runs_per_point']} run(s) each) over {escape(', '.join(doc['swept']))}; "
           f"controllers {escape(', '.join(doc['controllers']))}. Each fault is compared "
           "with the fault-free run of the same controller and noise; the order is judged "
           "on the maximum deviation |q<sub>faulty</sub> - q<sub>normal</sub>| on the "
           "faulty joint after the onset (mean over a point's runs). A step holds where "
           "the better controller's deviation is strictly smaller; ties are steps within "
           f"1 %. Source: <code>{escape(metrics.get('control_campaign_dir', ''))}</code>; "
           f"{doc['nonfinite_runs']} non-finite runs.</p>")
    out += _order_table(doc) + _fails(doc)
    out += "<h3>Per controller</h3>" + _controllers(doc)
    path = figures.get(FIGURE)
    if path is not None and Path(path).is_file():
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        cap = ("Control campaign: each controller's max deviation over the BVSC's against "
               "every swept parameter, per fault kind (line: median per level)")
        out += (f'<figure id="{FIGURE}"><img alt="{escape(cap)}" '
                f'src="data:image/png;base64,{data}"><figcaption>{escape(cap)} '
                f"(<code>figures/{FIGURE}</code>)</figcaption></figure>")
    return out
