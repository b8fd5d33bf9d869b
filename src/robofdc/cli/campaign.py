"""``robofdc campaign``: a grid or random design of scenarios run as Dask tasks."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robofdc.cli.common import add_command, add_robot_flag, model_overrides, robot_overrides

EXAMPLES = """
# a small design on two local workers; rerun the same command to resume
robofdc campaign examples/campaign-small.toml --out out/campaign --workers 2
# the fault-tolerant controllers over mismatch, noise, fault size and robot
robofdc campaign examples/control-campaign.toml --out out/control-campaign --workers 2
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "campaign", "robustness campaign over scenario parameters (Dask)",
                    EXAMPLES, "Robustness campaign: a grid or random design over scenario "
                    "parameters, one Dask task and one Parquet shard per design point, "
                    "aggregated into robustness metrics and figures; of the observers, or "
                    "with [campaign] kind = \"control\" of the fault-tolerant controllers.")
    p.add_argument("config", type=Path, metavar="CONFIG.toml",
                   help="campaign configuration ([campaign], [sweep] and scenario sections)")
    p.add_argument("--out", type=Path, required=True,
                   help="output directory (shards, setup, campaign_metrics.json or "
                   "control_campaign_metrics.json, figures); rerun the same command to resume")
    add_robot_flag(p)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="existing Dask scheduler, tcp://host:port, or local:N (a LocalCluster "
                   "of N workers; default: a LocalCluster of --workers)")
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes of the LocalCluster, one thread each (default 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from robofdc.campaign.design import load_campaign
    from robofdc.campaign.runner import check_out_dir, run_campaign
    from robofdc.errors import bad
    from robofdc.params import check_int

    check_int("--workers", args.workers, low=1, high=4096)
    if args.scheduler is not None and not args.scheduler.strip():
        raise bad("--scheduler", "a scheduler address such as tcp://127.0.0.1:8786",
                  args.scheduler)
    campaign = load_campaign(args.config, robot=robot_overrides(args),
                             model=model_overrides(args))
    check_out_dir(campaign, args.out)

    def say(msg: str) -> None:
        sys.stderr.write(f"campaign: {msg}\n")
        sys.stderr.flush()

    s = run_campaign(campaign, args.out, scheduler=args.scheduler, workers=args.workers,
                     progress=say)
    print(f"{s['points']} points: {s['computed']} computed, {s['reused']} reused, "
          f"{len(s['crashed'])} crashed, {s['nonfinite_runs']} non-finite runs; "
          f"tasks {s['tasks_s']:.1f} s ({s['shards_per_s']:.2f} shards/s), "
          f"total {s['wall_s']:.1f} s")
    for c in s["crashed"]:
        print(f"crashed: point {c['index']}: {c['error']}", file=sys.stderr)
    if s["metrics"]:
        print(f"metrics: {s['metrics']}")
    return 1 if s["crashed"] else 0
