"""One control-campaign task: a design point -> the controllers under every fault -> one shard.

A control campaign (``[campaign] kind = "control"``, :mod:`robofdc.campaign.control_design`)
has no setup: each task is a pure function of the campaign and the point index. At its
point's scenario it runs :func:`robofdc.control.experiment.control_experiment` (what
``robofdc control`` runs: every controller of ``[control_campaign] controllers`` under
the normal condition and every fault of ``faults``, as one batch, against a fault-free
batch of the same controller with the same noise, the ANHVSO in the loop)
``runs_per_point`` times, run ``r`` with the seed ``sub_seed(point seed, r)``, and
writes ``DIR/shards/point-NNNNNN.parquet`` atomically (as an observer task).

Shard layout: one row per (run, controller, condition); the condition ``normal`` is the
fault-free run itself (its deviations are 0). Columns: ``point``, ``run``, ``seed``,
``controller``, ``condition``; the point's effective parameters
(:data:`CONTROL_PARAM_COLUMNS`: ``robot`` and the scenario parameters of
:data:`robofdc.campaign.tasks.PARAM_COLUMNS` but ``fault_kind``); and the metrics of
:mod:`robofdc.control.experiment`, all on the true joint position:

* ``max_dev_rad``, ``rms_dev_rad`` (lists, one per joint, rad): max / RMS of
  ``|q_faulty - q_normal|`` after the onset; ``max_dev_j2_rad``, ``max_dev_j3_rad``,
  ``max_dev_fault_joint_rad`` and the same ``rms_dev_*``: joints 2, 3 and the faulty one;
* ``rms_tracking_rad`` (list, rad): RMS of ``q - q_ref`` after the transient;
* ``chattering`` (list) and ``chattering_fault_joint``: the chattering index (share of
  the torque variance above ``chatter_cutoff_hz``);
* ``peak_tau_Nm`` (list, N*m): the largest ``|tau|`` of the whole run, start-up
  included; ``effort_limit_Nm`` (list, N*m; NaN where the robot model states none, as
  the PUMA 560's) and ``peak_tau_over_limit`` (list; NaN where no limit);
  ``has_effort_limit``;
* ``finite``: the run's position and torque stayed finite.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from robofdc.campaign.control_design import point_control_settings
from robofdc.campaign.design import Campaign, point_scenario, point_sections
from robofdc.campaign.tasks import PARAM_COLUMNS, point_params, shard_path
from robofdc.io import atomic_outputs
from robofdc.seeds import sub_seed

#: Effective parameters recorded in every row of a control shard, with units.
CONTROL_PARAM_COLUMNS: dict[str, str] = {
    "robot": "-", **{k: u for k, u in PARAM_COLUMNS.items() if k != "fault_kind"}}
#: Units of the metric columns.
METRIC_UNITS: dict[str, str] = {
    "max_dev_rad": "rad", "rms_dev_rad": "rad", "max_dev_j2_rad": "rad",
    "max_dev_j3_rad": "rad", "max_dev_fault_joint_rad": "rad", "rms_dev_j2_rad": "rad",
    "rms_dev_j3_rad": "rad", "rms_dev_fault_joint_rad": "rad", "rms_tracking_rad": "rad",
    "chattering": "-", "chattering_fault_joint": "-", "peak_tau_Nm": "N*m",
    "effort_limit_Nm": "N*m", "peak_tau_over_limit": "-"}


def _rows(res: dict, run: int, seed: int, index: int, params: dict, add) -> int:
    """Append the rows of one experiment; returns how many runs were not finite."""
    meta = res["meta"]
    limit = np.array([np.nan if x is None else x for x in meta["effort_limit_Nm"]])
    j = meta["fault_joints"][0] - 1
    bad = 0
    for name, by_cond in res["metrics"].items():
        for cond, m in by_cond.items():
            mx = np.asarray(m["max_position_difference_rad"])
            rms = np.asarray(m["rms_position_difference_rad"])
            peak = np.asarray(m["peak_abs_torque_Nm"])
            chat = np.asarray(m["chattering_index"])
            add("point", index)
            add("run", run)
            add("seed", seed)
            add("controller", name)
            add("condition", cond)
            for k, v in params.items():
                add(k, v)
            add("max_dev_rad", mx.tolist())
            add("rms_dev_rad", rms.tolist())
            for what, arr in (("max", mx), ("rms", rms)):
                add(f"{what}_dev_j2_rad", float(arr[1]))
                add(f"{what}_dev_j3_rad", float(arr[2]))
                add(f"{what}_dev_fault_joint_rad", float(arr[j]))
            add("rms_tracking_rad", list(m["rms_tracking_error_rad"]))
            add("chattering", chat.tolist())
            add("chattering_fault_joint", float(chat[j]))
            add("peak_tau_Nm", peak.tolist())
            add("effort_limit_Nm", limit.tolist())
            add("peak_tau_over_limit", (peak / limit).tolist())
            add("has_effort_limit", bool(np.isfinite(limit).all()))
            add("finite", bool(m["finite"]))
            bad += not m["finite"]
    return bad


def control_point_table(campaign: Campaign, index: int) -> tuple[pa.Table, int]:
    """Run point ``index``'s controllers and build its shard table.

    Returns
    -------
    table : pyarrow.Table
        The shard (module notes), with its Parquet metadata.
    nonfinite : int
        Runs (controller x condition x run) whose position or torque left the finite numbers.
    """
    from robofdc.control.experiment import control_experiment
    point = campaign.points[index]
    sc = point_scenario(campaign, point)
    sections = point_sections(campaign, point)
    cc = sections["control_campaign"]
    settings = point_control_settings(sections, point.values)
    params = {"robot": sc.robot.label, **point_params(sc, point.values),
              "fault_joint": int(sc.fault.joint[0])}
    cols: dict[str, list] = {}

    def add(name: str, value) -> None:
        cols.setdefault(name, []).append(value)

    nonfinite = 0
    for r in range(campaign.settings.runs_per_point):
        seed = sub_seed(point.seed, r)
        res = control_experiment(sc, settings, controllers=cc.controllers, faults=cc.faults,
                                 seed=seed, observer_gains=sections["observers"],
                                 transient_s=cc.transient_s,
                                 chatter_cutoff_hz=cc.chatter_cutoff_hz)
        nonfinite += _rows(res, r, seed, index, params, add)
    table = pa.table(cols)
    meta = {"robofdc.design_hash": campaign.design_hash, "robofdc.kind": "control",
            "robofdc.point": json.dumps({"index": index, "seed": point.seed,
                                         "values": point.values}, sort_keys=True),
            "robofdc.units": json.dumps({**CONTROL_PARAM_COLUMNS, **METRIC_UNITS})}
    return table.replace_schema_metadata(meta), nonfinite


def run_control_point(campaign: Campaign, out_dir: str, index: int) -> dict:
    """Dask task: compute control point ``index`` and write its shard atomically.

    Returns
    -------
    dict
        ``{"index", "rows", "nonfinite_runs", "seconds"}`` (as
        :func:`robofdc.campaign.tasks.run_point`).
    """
    t = time.perf_counter()
    table, nonfinite = control_point_table(campaign, index)
    with atomic_outputs() as outs:
        pq.write_table(table, outs.path(shard_path(out_dir, index)), compression="zstd")
    return {"index": index, "rows": table.num_rows, "nonfinite_runs": nonfinite,
            "seconds": time.perf_counter() - t}

