"""Aggregate a control campaign's shards: ``DIR/control_campaign_metrics.json`` and
``DIR/control_robustness.png``.

The question a control campaign answers is where the adaptive chain
``AMFBVSC < MFBVSC < FBVSC < BVSC`` (:data:`~robofdc.campaign.control_design.CHAIN`)
holds in the **maximum deviation from the fault-free run on the faulty joint**
(``max_dev_fault_joint_rad``, the quantity of the paper's Figs. 9-11). Per design point
and fault kind the deviation of each controller is the mean over the point's runs;
a run that left the finite numbers makes the point's deviation NaN, which no
comparison passes. Per fault kind ``order`` holds:

* ``chain``: the points where the whole chain holds (strictly), their share;
* ``links``: each step (``AMFBVSC < MFBVSC``, ``MFBVSC < FBVSC``, ``FBVSC < BVSC``): the
  share where it holds, the margin ``worse / better`` (min, median, max over points;
  > 1 where the step holds) and ``ties``, the points within 1 % (where "holds" is a
  matter of rounding);
* ``fails``: every point where the chain does not hold, with its swept values, the
  deviations and the steps that fail.

``by_parameter[key]`` repeats the chain share and the median ratio of each controller's
deviation to the BVSC's per level of every swept key (levels and bins as the observer
campaign's, :func:`robofdc.campaign.results.levels`). ``controllers`` summarises each
controller: deviations on joints 2, 3 and the faulty one, chattering index and tracking
error of the fault-free run, the largest ``|tau|`` over the effort limit (None where
the robot model states no limit) and the share of finite runs.

The figure has one panel per (fault kind, swept key): each controller's deviation over
the BVSC's at every point, against the key, with the median per level.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from robofdc.campaign.control_design import CHAIN
from robofdc.campaign.control_tasks import CONTROL_PARAM_COLUMNS
from robofdc.campaign.design import SWEEP_KEYS, Campaign
from robofdc.campaign.results import clean_json, levels
from robofdc.campaign.tasks import shard_path
from robofdc.errors import bad
from robofdc.io import atomic_outputs
from robofdc.plotstyle import CONTROLLER_COLORS

METRICS_FILE = "control_campaign_metrics.json"
FIGURE_FILE = "control_robustness.png"
#: The deviation the order is judged on.
METRIC = "max_dev_fault_joint_rad"
#: Relative difference under which a step is reported as a tie.
TIE = 0.01
#: The steps of the chain, best first: (better, worse).
LINKS: tuple[tuple[str, str], ...] = tuple(zip(CHAIN[:-1], CHAIN[1:]))


def read_control_shards(campaign: Campaign, out_dir: str | Path) -> dict[str, np.ndarray]:
    """Every shard's rows, concatenated in point order, as columns (lists as object
    arrays)."""
    table = pa.concat_tables([pq.read_table(shard_path(out_dir, p.index))
                              .replace_schema_metadata(None) for p in campaign.points])
    return {name: np.asarray(table.column(name).to_pylist(), dtype=object)
            if pa.types.is_list(table.schema.field(name).type)
            else table.column(name).to_numpy(zero_copy_only=False)
            for name in table.column_names}


def _deviation(cols: dict, n_points: int, controllers, faults) -> dict:
    """(controller, fault) -> array of shape (n_points,): mean of the metric over each
    point's runs, NaN where a run was not finite."""
    out = {}
    for c in controllers:
        for f in faults:
            m = (cols["controller"] == c) & (cols["condition"] == f)
            v = np.where(cols["finite"][m].astype(bool), cols[METRIC][m].astype(float), np.nan)
            p = cols["point"][m].astype(int)
            s = np.bincount(p, weights=v, minlength=n_points)
            k = np.bincount(p, minlength=n_points)
            out[c, f] = np.where(k > 0, s / np.maximum(k, 1), np.nan)
    return out


def _range(x: np.ndarray) -> dict:
    x = x[np.isfinite(x)]
    if not x.size:
        return {"min": None, "median": None, "max": None}
    return {"min": float(x.min()), "median": float(np.median(x)), "max": float(x.max())}


def _order(dev: dict, fault: str, mask: np.ndarray) -> dict:
    """Chain and step shares over the points of ``mask``."""
    n = int(mask.sum())
    held = np.ones(mask.size, dtype=bool)
    links = []
    for better, worse in LINKS:
        a, b = dev[better, fault], dev[worse, fault]
        ok = a < b  # NaN compares False: a non-finite point never holds
        held &= ok
        ratio = np.where(a > 0, b / np.where(a > 0, a, 1.0), np.nan)
        links.append({"better": better, "worse": worse, "holds": int(ok[mask].sum()),
                      "share": float(ok[mask].mean()) if n else None,
                      "ties": int((np.abs(ratio[mask] - 1.0) < TIE).sum()),
                      "ratio": _range(ratio[mask])})
    return {"points": n, "chain": {"holds": int(held[mask].sum()),
                                   "share": float(held[mask].mean()) if n else None},
            "links": links, "_held": held}


def aggregate_control(campaign: Campaign, out_dir: str | Path, cols: dict | None = None
                      ) -> tuple[dict, dict]:
    """``(metrics, deviations)``: the JSON document of ``control_campaign_metrics.json``
    (module notes) and ``(controller, fault) -> array (n_points,)`` of the deviation the
    order is judged on, rad."""
    cols = read_control_shards(campaign, out_dir) if cols is None else cols
    n = len(campaign.points)
    cc = campaign.sections["control_campaign"]
    controllers, faults = list(cc.controllers), list(cc.faults)
    dev = _deviation(cols, n, controllers, faults)
    swept = [k for k in SWEEP_KEYS if k in campaign.sweep]
    # the first row of every point (rows are in point order): its parameters
    first = np.searchsorted(cols["point"].astype(int), np.arange(n))
    doc: dict[str, Any] = {
        "kind": "control", "design_hash": campaign.design_hash,
        "design": campaign.settings.design, "points": n,
        "runs_per_point": campaign.settings.runs_per_point, "controllers": controllers,
        "faults": faults, "chain": list(CHAIN), "metric": METRIC, "swept": swept,
        "units": {k: CONTROL_PARAM_COLUMNS[k] for k in swept},
        "nonfinite_runs": int((~cols["finite"].astype(bool)).sum()),
        "order": {}, "by_parameter": {}, "controllers_summary": {},
        "effort_limit_Nm": {}}
    everywhere = np.ones(n, dtype=bool)
    for f in faults:
        o = _order(dev, f, everywhere)
        held = o.pop("_held")
        o["fails"] = [{"point": int(i), "values": campaign.points[i].values,
                       "deviation_rad": {c: dev[c, f][i] for c in CHAIN},
                       "failed": [f"{a} < {b}" for a, b in LINKS
                                  if not dev[a, f][i] < dev[b, f][i]]}
                      for i in np.flatnonzero(~held)]
        doc["order"][f] = o
    for key in swept:
        labels, idx, edges = levels(cols[key][first])
        entry: dict[str, Any] = {"unit": CONTROL_PARAM_COLUMNS[key], "levels": labels}
        if edges is not None:
            entry["bin_edges"] = edges
        for f in faults:
            per = [_order(dev, f, idx == b) for b in range(len(labels))]
            entry[f] = {"points": [p["points"] for p in per],
                        "chain_share": [p["chain"]["share"] for p in per],
                        "ratio_to_BVSC": {c: [_range(dev[c, f][idx == b] /
                                                     dev["BVSC", f][idx == b])["median"]
                                              for b in range(len(labels))]
                                          for c in controllers if c != "BVSC"}}
        doc["by_parameter"][key] = entry
    for c in controllers:
        m = cols["controller"] == c
        normal = m & (cols["condition"] == "normal")
        over = np.concatenate([np.asarray(x, dtype=float) for x in cols["peak_tau_over_limit"][m]])
        s = {f: {k: _range(cols[k][m & (cols["condition"] == f)].astype(float))
                 for k in ("max_dev_fault_joint_rad", "rms_dev_fault_joint_rad",
                           "max_dev_j2_rad", "max_dev_j3_rad")} for f in faults}
        s["normal"] = {"chattering_fault_joint":
                       _range(cols["chattering_fault_joint"][normal].astype(float)),
                       "rms_tracking_fault_joint_rad": _range(np.array(
                           [t[j - 1] for t, j in zip(cols["rms_tracking_rad"][normal],
                                                     cols["fault_joint"][normal])]))}
        s["peak_tau_over_limit_max"] = float(np.nanmax(over)) if np.isfinite(over).any() \
            else None
        s["finite_share"] = float(cols["finite"][m].astype(bool).mean())
        doc["controllers_summary"][c] = s
    for robot in dict.fromkeys(cols["robot"].tolist()):
        lim = np.asarray(cols["effort_limit_Nm"][cols["robot"] == robot][0], dtype=float)
        doc["effort_limit_Nm"][robot] = lim.tolist() if np.isfinite(lim).all() else None
    return doc, dev


def _x(values: list, labels: list) -> tuple[np.ndarray, bool]:
    """Plot positions of a column: the values, or the level index of a non-numeric one."""
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in labels)
    if numeric:
        return np.asarray(values, dtype=float), True
    return np.asarray([labels.index(v) for v in values], dtype=float), False


def robustness_figure(campaign: Campaign, doc: dict, dev: dict, cols: dict, path: Path) -> None:
    """Deviation ratio to the BVSC's vs every swept key, one row per fault kind."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    faults, swept = doc["faults"], doc["swept"]
    shown = [c for c in doc["controllers"] if c != "BVSC"]
    first = {int(p): i for i, p in reversed(list(enumerate(cols["point"])))}
    fig, axes = plt.subplots(len(faults), len(swept), squeeze=False, sharey="row",
                             figsize=(3.3 * len(swept) + 1, 2.9 * len(faults)),
                             constrained_layout=True)
    rng = np.random.default_rng(0)  # jitter of categorical levels only
    for row, f in enumerate(faults):
        for col, key in enumerate(swept):
            ax = axes[row, col]
            entry = doc["by_parameter"][key]
            vals = [cols[key][first[p.index]] for p in campaign.points]
            x, numeric = _x([v.item() if hasattr(v, "item") else v for v in vals],
                            entry["levels"])
            if not numeric:
                x = x + rng.uniform(-0.15, 0.15, x.size)
            for c in shown:
                ratio = dev[c, f] / dev["BVSC", f]
                ax.scatter(x, ratio, s=10, alpha=0.6, color=CONTROLLER_COLORS[c],
                           label=c if (row, col) == (0, 0) else None)
                lx = np.asarray(entry["levels"], dtype=float) if numeric else \
                    np.arange(len(entry["levels"]))
                ly = [np.nan if v is None else v for v in entry[f]["ratio_to_BVSC"][c]]
                ax.plot(lx, ly, color=CONTROLLER_COLORS[c], lw=1.2)
            ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
            ax.set_yscale("log")
            if not numeric:
                ax.set_xticks(range(len(entry["levels"])), [str(v) for v in entry["levels"]])
            ax.set_xlabel(f"{key} [{entry['unit']}]")
            if col == 0:
                ax.set_ylabel(f"{f}: max dev / BVSC's [-]")
            share = entry[f]["chain_share"]
            ax.set_title("chain holds: " + " ".join(
                "-" if s is None else f"{100 * s:.0f}%" for s in share), fontsize=8)
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Control campaign ({doc['points']} points): max deviation from the "
                 f"fault-free run on the faulty joint,\nover the BVSC's (line: median per level)")
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)


def write_control_results(campaign: Campaign, out_dir: str | Path,
                          figures: bool = True) -> Path:
    """Aggregate the shards; write the metrics and the figure atomically."""
    out = Path(out_dir)
    cols = read_control_shards(campaign, out)
    doc, dev = aggregate_control(campaign, out, cols)
    with atomic_outputs() as outs:
        if figures:
            robustness_figure(campaign, doc, dev, cols, outs.path(out / FIGURE_FILE))
        outs.path(out / METRICS_FILE).write_text(
            json.dumps(clean_json(doc), indent=1, sort_keys=True, allow_nan=False))
    return out / METRICS_FILE


def load_control_results(out_dir: str | Path, flag: str = "--control-campaign"
                         ) -> tuple[dict, Path | None]:
    """A finished control campaign's metrics and figure (for the report).

    Raises
    ------
    ConfigError
        When ``out_dir`` holds no readable ``control_campaign_metrics.json``.
    """
    path = Path(out_dir) / METRICS_FILE
    try:
        doc = json.loads(path.read_text())
        if doc.get("kind") != "control":
            raise ValueError
    except (OSError, ValueError, AttributeError):
        raise bad(flag, f"a finished control campaign's directory (with {METRICS_FILE})",
                  str(out_dir)) from None
    fig = Path(out_dir) / FIGURE_FILE
    return doc, fig if fig.is_file() else None
