"""Aggregate a campaign's shards into ``DIR/campaign_metrics.json`` and figures.

Metrics per observer (definitions in :mod:`robofdc.detection.metrics`), overall and as a
function of every swept parameter:

* ``accuracy``: the classifier's per-class window accuracy (fraction 0..1; normal
  windows of every run, faulty windows of the runs of each fault class) and the mean
  over the classes present (``average``);
* ``detection_rate``: detected fault runs / fault runs;
* ``delay_s``: mean and median detection delay of the detected fault runs, s;
* ``false_alarm_fraction``: alarming normal windows / normal windows, pooled;
* ``false_alarms_per_s``: mean over runs, 1/s;
* ``isolation_accuracy``: fault runs isolated to their faulty joint / fault runs;
* ``magnitude_error_Nm``: mean absolute error of the fault estimate on actuator and
  actuator-sensor runs (and ``..._bias_corrected``), N*m;
* ``auc``: area under the detector's ROC curve.

A swept parameter with at most :data:`MAX_LEVELS` distinct values is reported per
value; one with more (a random design) in :data:`N_BINS` bins of equal counts, each
reported at the median of its values.

Figures (one colour per observer, :data:`robofdc.plotstyle.OBSERVER_COLORS`):
``vs_<key>.png`` for every swept key (classifier accuracy, detection delay,
false-alarm fraction and isolation accuracy against the key) and ``roc.png``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from robofdc.campaign.design import SWEEP_KEYS, Campaign
from robofdc.campaign.tasks import PARAM_COLUMNS, shard_path
from robofdc.detection import roc_from_histograms
from robofdc.faults import CLASSES
from robofdc.io import atomic_outputs
from robofdc.plotstyle import OBSERVER_COLORS

MAX_LEVELS = 12
N_BINS = 6
METRICS_FILE = "campaign_metrics.json"


def read_shards(campaign: Campaign, out_dir: str | Path) -> pa.Table:
    """All shards of the campaign, concatenated in point order."""
    tables = [pq.read_table(shard_path(out_dir, p.index)) for p in campaign.points]
    return pa.concat_tables([t.replace_schema_metadata(None) for t in tables])


def _nanmean(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def summarise(cols: dict[str, np.ndarray], hist_n: np.ndarray, hist_f: np.ndarray,
              mask: np.ndarray) -> dict[str, Any]:
    """Metrics of the rows selected by ``mask`` (one observer)."""
    kind = cols["fault_kind"][mask]
    fault = kind != "none"
    acc: dict[str, float] = {}
    nw = cols["clf_normal_windows"][mask].sum()
    acc["normal"] = float(cols["clf_normal_correct"][mask].sum() / nw) if nw else float("nan")
    for c in CLASSES[1:]:
        m = kind == c
        fw = cols["clf_fault_windows"][mask][m].sum()
        acc[c] = float(cols["clf_fault_correct"][mask][m].sum() / fw) if fw else float("nan")
    vals = [v for v in acc.values() if np.isfinite(v)]
    acc["average"] = float(np.mean(vals)) if vals else float("nan")
    det = cols["detected"][mask][fault]
    delay = cols["delay_s"][mask][fault]
    delay = delay[np.isfinite(delay)]
    nwin = cols["normal_windows"][mask]
    fa = cols["false_alarm_fraction"][mask]
    act = np.isin(kind, ("actuator", "actuator-sensor"))
    iso = cols["isolated_joint"][mask][fault] == cols["fault_joint"][mask][fault]
    _, _, _, auc = roc_from_histograms(hist_n[mask], hist_f[mask])
    return {
        "runs": int(mask.sum()), "fault_runs": int(fault.sum()),
        "accuracy": acc,
        "detection_rate": float(det.mean()) if det.size else float("nan"),
        "delay_s": {"mean": float(delay.mean()) if delay.size else float("nan"),
                    "median": float(np.median(delay)) if delay.size else float("nan")},
        "false_alarm_fraction": float(np.nansum(fa * nwin) / nwin.sum()) if nwin.sum()
        else float("nan"),
        "false_alarms_per_s": _nanmean(cols["false_alarms_per_s"][mask]),
        "isolation_accuracy": float(iso.mean()) if iso.size else float("nan"),
        "magnitude_error_Nm": _nanmean(np.abs(cols["magnitude_error_Nm"][mask][act])),
        "magnitude_error_bias_corrected_Nm":
            _nanmean(np.abs(cols["magnitude_error_bias_corrected_Nm"][mask][act])),
        "auc": auc,
    }


def levels(values: np.ndarray) -> tuple[list, np.ndarray, list | None]:
    """Report levels of one parameter column.

    Returns
    -------
    labels : list
        Level values (bin medians for binned numeric columns).
    index : ndarray of shape (n_rows,), int
        Level of each row.
    edges : list or None
        Bin edges when binned.
    """
    uniq = list(dict.fromkeys(sorted(values.tolist())))
    if len(uniq) <= MAX_LEVELS or values.dtype.kind not in "fiu":
        idx = np.asarray([uniq.index(v) for v in values.tolist()])
        return uniq, idx, None
    edges = np.unique(np.quantile(values.astype(float), np.linspace(0, 1, N_BINS + 1)))
    idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, edges.size - 2)
    labels = [float(np.median(values[idx == b])) if np.any(idx == b) else float("nan")
              for b in range(edges.size - 1)]
    return labels, idx, edges.tolist()


def aggregate(campaign: Campaign, out_dir: str | Path) -> tuple[dict, dict]:
    """``(metrics, curves)``: the JSON document and the ROC curves per observer."""
    table = read_shards(campaign, out_dir)
    hist_n = np.asarray(table.column("hist_normal").to_pylist(), dtype=np.int64)
    hist_f = np.asarray(table.column("hist_fault").to_pylist(), dtype=np.int64)
    cols = {name: table.column(name).to_numpy(zero_copy_only=False)
            for name in table.column_names if name not in ("hist_normal", "hist_fault")}
    observers = list(dict.fromkeys(cols["observer"].tolist()))
    swept = [k for k in SWEEP_KEYS if k in campaign.sweep]
    doc: dict[str, Any] = {
        "design_hash": campaign.design_hash, "design": campaign.settings.design,
        "points": len(campaign.points), "runs": int(table.num_rows // max(1, len(observers))),
        "observers": observers, "swept": swept, "units": {k: PARAM_COLUMNS[k] for k in swept},
        "nonfinite_runs": int((~cols["finite"].astype(bool)).sum()),
        "overall": {}, "by_parameter": {},
    }
    curves = {}
    for name in observers:
        m = cols["observer"] == name
        doc["overall"][name] = summarise(cols, hist_n, hist_f, m)
        fpr, tpr, _, auc = roc_from_histograms(hist_n[m], hist_f[m])
        curves[name] = (fpr, tpr, auc)
    for key in swept:
        labels, idx, edges = levels(cols[key])
        entry: dict[str, Any] = {"unit": PARAM_COLUMNS[key], "levels": labels}
        if edges is not None:
            entry["bin_edges"] = edges
        for name in observers:
            m = cols["observer"] == name
            entry[name] = [summarise(cols, hist_n, hist_f, m & (idx == b))
                           for b in range(len(labels))]
        doc["by_parameter"][key] = entry
    return doc, curves


def clean_json(obj: Any) -> Any:
    """NaN -> None (and NumPy scalars -> Python) for strict JSON."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v) for v in obj]
    if isinstance(obj, np.generic):
        return clean_json(obj.item())
    return obj


_PANELS = (("accuracy", "classifier accuracy (mean over classes) [%]",
            lambda s: 100 * s["accuracy"]["average"]),
           ("delay", "detection delay (mean) [s]", lambda s: s["delay_s"]["mean"]),
           ("false_alarms", "false-alarm fraction of normal windows [%]",
            lambda s: 100 * s["false_alarm_fraction"]),
           ("isolation", "fault-joint isolation accuracy [%]",
            lambda s: 100 * s["isolation_accuracy"]))


def _label(key: str) -> str:
    unit = PARAM_COLUMNS[key]
    return f"{key} ({SWEEP_KEYS[key].doc}) [{unit}]"


def _fig_vs(doc: dict, key: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entry = doc["by_parameter"][key]
    labels = entry["levels"]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in labels)
    x = np.asarray(labels, dtype=float) if numeric else np.arange(len(labels))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    for ax, (_, ylabel, get) in zip(axes.flat, _PANELS):
        for name in doc["observers"]:
            y = [get(s) if s["runs"] else np.nan for s in entry[name]]
            y = [np.nan if v is None else v for v in y]
            ax.plot(x, y, marker="o", color=OBSERVER_COLORS.get(name, "k"), label=name)
        ax.set_xlabel(_label(key))
        ax.set_ylabel(ylabel)
        if not numeric:
            ax.set_xticks(x, [str(v) for v in labels])
        ax.grid(alpha=0.3)
    axes[0, 0].legend(title="observer", fontsize=8)
    fig.suptitle(f"campaign metrics vs {key} ({doc['points']} points, {doc['runs']} runs)")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def _fig_roc(curves: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5), constrained_layout=True)
    for name, (fpr, tpr, auc) in curves.items():
        ax.plot(fpr, tpr, color=OBSERVER_COLORS.get(name, "k"),
                label=f"{name} (AUC {auc:.3f})")
    chance = np.concatenate([[0.0], np.logspace(-4, 0, 200)])  # straight only on linear axes
    ax.plot(chance, chance, color="0.6", ls=":", lw=0.8, label="chance")
    ax.set_xscale("symlog", linthresh=1e-3)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.01)
    ax.set_xlabel("false-positive rate (normal windows alarming) [-]")
    ax.set_ylabel("true-positive rate (faulty windows alarming) [-]")
    ax.set_title("ROC of the residual-energy threshold detector")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def write_results(campaign: Campaign, out_dir: str | Path, figures: bool = True) -> Path:
    """Aggregate the shards; write ``campaign_metrics.json`` and figures atomically."""
    out = Path(out_dir)
    doc, curves = aggregate(campaign, out)
    with atomic_outputs() as outs:
        if figures:
            for key in doc["swept"]:
                _fig_vs(doc, key, outs.path(out / f"vs_{key}.png"))
            _fig_roc(curves, outs.path(out / "roc.png"))
        outs.path(out / METRICS_FILE).write_text(
            json.dumps(clean_json(doc), indent=1, sort_keys=True, allow_nan=False))
    return out / METRICS_FILE
