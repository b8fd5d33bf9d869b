"""Run a campaign's tasks on Dask, resumably.

:func:`run_campaign` does, in order:

1. **manifest.** ``DIR/campaign.json`` records the design hash
   (:func:`robofdc.campaign.design.design_hash`), the number of points and the
   configuration. A directory holding another design is refused (ConfigError) before
   anything is written; a new directory gets the manifest first.
2. **clean-up.** Temporary files (``.*.tmp``) left by a killed run are removed; a
   shard that cannot be read or holds another design hash is removed too. Temporary
   names are never read.
3. **setup** (:func:`robofdc.campaign.tasks.prepare_setup`), in this process, after the
   cluster is reached and only when some shard is missing; reused when present. A
   control campaign (``[campaign] kind = "control"``) has none.
4. **tasks.** Every point without a complete shard is one Dask task
   (:func:`robofdc.campaign.tasks.run_point`; a control campaign's:
   :func:`robofdc.campaign.control_tasks.run_control_point`). By default the command starts its own
   :class:`dask.distributed.LocalCluster` of ``workers`` processes with one thread each
   (numba kernels and the GIL make threads useless here); with ``scheduler`` it
   connects to an existing cluster and leaves it as it is (its workers must see
   ``DIR`` at the same path). A worker that dies is replaced by its nanny and its task
   rescheduled by Dask; a task that raises is reported as crashed and its shard is
   left missing (a rerun retries it).
5. **results** (:func:`robofdc.campaign.results.write_results`; a control campaign's:
   :func:`robofdc.campaign.control_results.write_control_results`) once every shard exists.

Because each point's seed depends only on the campaign seed and its index, and the
setup is stored, a campaign killed at any moment and rerun with the same command
computes only the missing shards and ends with the same shards and metrics as an
uninterrupted run.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

from robofdc.campaign.design import FORMAT_VERSION, Campaign
from robofdc.campaign.tasks import SETUP, SHARDS, prepare_setup, run_point, shard_path
from robofdc.cluster import dask_client
from robofdc.config import as_dict
from robofdc.errors import ConfigError, bad
from robofdc.io import remove_temporaries, table_metadata
from robofdc.params import check_int

MANIFEST = "campaign.json"


def check_out_dir(campaign: Campaign, out_dir: str | Path) -> bool:
    """Refuse an output directory that is a file or holds another design.

    Returns
    -------
    bool
        Whether ``DIR`` already holds this campaign (a resume).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise bad("--out", "a directory", str(out))
    man = out / MANIFEST
    if not man.exists():
        return False
    try:
        doc = json.loads(man.read_text())
        old = doc["design_hash"]
    except (OSError, ValueError, KeyError, TypeError):
        raise bad("--out", f"a campaign directory with a readable {MANIFEST}",
                  str(man)) from None
    if old != campaign.design_hash:
        raise ConfigError(f"--out: {out} holds another campaign (design hash {old[:12]}, "
                          f"this configuration's is {campaign.design_hash[:12]}); "
                          f"use a new directory")
    return True


def _write_manifest(campaign: Campaign, out: Path) -> None:
    from robofdc import __version__
    out.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT_VERSION, "design_hash": campaign.design_hash,
           "robofdc_version": __version__, "design": campaign.settings.design,
           "points": len(campaign.points), "runs_per_point": campaign.settings.runs_per_point,
           "campaign": as_dict(campaign.settings), "sweep": campaign.sweep,
           "sections": as_dict(campaign.sections)}
    if campaign.robots:  # [sweep] robot: every robot's sections
        doc["robots"] = {name: as_dict(secs) for name, secs in campaign.robots.items()}
    tmp = out / f".{MANIFEST}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True))
    os.replace(tmp, out / MANIFEST)


def clean_temporaries(out_dir: str | Path) -> int:
    """Remove temporary files of interrupted writes; returns how many."""
    return sum(remove_temporaries(Path(out_dir) / sub) for sub in ("", SHARDS, SETUP))


def shard_ok(path: Path, design_hash: str) -> bool:
    """Whether ``path`` is a complete, readable shard of this design."""
    return table_metadata(path, "robofdc.design_hash") == design_hash


def missing_points(campaign: Campaign, out_dir: str | Path) -> tuple[list[int], int]:
    """Indices of points without a complete shard, and how many bad shards were removed."""
    missing, removed = [], 0
    for p in campaign.points:
        path = shard_path(out_dir, p.index)
        if path.exists():
            if shard_ok(path, campaign.design_hash):
                continue
            path.unlink()
            removed += 1
        missing.append(p.index)
    return missing, removed


def run_campaign(campaign: Campaign, out_dir: str | Path, *, scheduler: str | None = None,
                 workers: int = 2, progress: Callable[[str], None] | None = None) -> dict:
    """Run (or resume) a campaign into ``out_dir``.

    Parameters
    ----------
    campaign : Campaign
    out_dir : path
        Output directory (created).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``) or ``local:N``
        (:func:`robofdc.cluster.dask_client`); default: start a LocalCluster of ``workers``.
    workers : int
        Worker processes of the LocalCluster (one thread each).
    progress : callable, optional
        Called with one-line status messages.

    Returns
    -------
    dict
        ``points``, ``computed`` (tasks run now), ``reused`` (shards found),
        ``crashed`` (list of ``{"index", "error"}``), ``nonfinite_runs``,
        ``temporaries_removed``, ``bad_shards_removed``, ``setup_s``, ``tasks_s``
        (wall time of the task phase, setup excluded), ``shards_per_s``, ``wall_s``, ``metrics``
        (path of ``campaign_metrics.json``, ``control_campaign_metrics.json`` for a control
        campaign, or None when some shard is missing).
    """
    workers = check_int("--workers", workers, low=1, high=4096)
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    out = Path(out_dir)
    check_out_dir(campaign, out)
    _write_manifest(campaign, out)
    (out / SHARDS).mkdir(exist_ok=True)
    n_tmp = clean_temporaries(out)
    missing, removed = missing_points(campaign, out)
    say(f"{len(campaign.points)} points, {len(campaign.points) - len(missing)} shards "
        f"present, {len(missing)} to compute")
    summary = {"points": len(campaign.points), "reused": len(campaign.points) - len(missing),
               "computed": 0, "crashed": [], "nonfinite_runs": 0,
               "temporaries_removed": n_tmp, "bad_shards_removed": removed, "setup_s": 0.0}
    t = time.perf_counter()
    control = campaign.settings.kind == "control"
    if missing:
        from dask.distributed import as_completed

        from robofdc.campaign.control_tasks import run_control_point
        # connect first: a wrong --scheduler fails before minutes of setup
        with dask_client(scheduler, workers) as client:
            ts = time.perf_counter()
            if not control:
                prepare_setup(campaign, out, say)
            summary["setup_s"] = time.perf_counter() - ts
            t = time.perf_counter()
            camp = client.scatter(campaign, broadcast=True)
            key = campaign.design_hash[:12]
            task = run_control_point if control else run_point
            futures = [client.submit(task, camp, str(out.resolve()), i,
                                     key=f"robofdc-campaign-{key}-{i:06d}", pure=False)
                       for i in missing]
            done = 0
            for fut in as_completed(futures):
                done += 1
                try:
                    res = fut.result()
                    summary["computed"] += 1
                    summary["nonfinite_runs"] += res["nonfinite_runs"]
                except Exception as exc:  # noqa: BLE001 - reported, the rest go on
                    idx = int(fut.key.rsplit("-", 1)[1])
                    summary["crashed"].append({"index": idx, "error":
                                               f"{exc.__class__.__name__}: {exc}"})
                if done % max(1, len(futures) // 20) == 0 or done == len(futures):
                    say(f"tasks {done}/{len(futures)}")
                fut.release()
    tasks_s = time.perf_counter() - t
    if missing:
        # no task of this campaign runs now: temporaries of killed workers can go
        summary["temporaries_removed"] += clean_temporaries(out)
    summary["tasks_s"] = tasks_s
    summary["shards_per_s"] = summary["computed"] / tasks_s if summary["computed"] else 0.0
    still, _ = missing_points(campaign, out)
    summary["metrics"] = None
    if not still and control:
        from robofdc.campaign.control_results import write_control_results
        summary["metrics"] = str(write_control_results(campaign, out))
    elif not still:
        from robofdc.campaign.results import write_results
        summary["metrics"] = str(write_results(campaign, out))
    summary["wall_s"] = time.perf_counter() - t0
    return summary
