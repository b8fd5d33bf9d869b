"""``robofdc reproduce``: the whole paper pipeline and its self-contained HTML report."""

from __future__ import annotations

import argparse
from pathlib import Path

from robofdc.cli.common import (add_command, add_robot_flag, int_arg, model_overrides,
                                robot_overrides)

EXAMPLES = """
# the paper end to end at the quick scale (make run): out/rep/report.html
robofdc reproduce --out out/rep
# at paper scale (2,000,000 samples), another seed
robofdc reproduce --out out/paper --scale paper --seed 1
# with a finished control campaign's order table and figure in the report
robofdc reproduce --out out/rep --control-campaign out/control-campaign
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "reproduce", "the paper end to end: simulation, observers, SVM, "
                    "controllers; writes report.html, metrics.json, figures/", EXAMPLES)
    p.add_argument("--out", type=Path, required=True, help="output directory (replaced as a "
                   "whole, only once the new report is complete)")
    p.add_argument("--scale", default="quick",
                   help="quick (default, 10,000 samples from 364 runs) | paper (2,000,000 "
                   "samples) | smoke (seconds; tests only)")
    p.add_argument("--seed", type=int_arg("--seed"), default=0, help="seed of every draw")
    p.add_argument("--config", type=Path, help="TOML configuration: scenario sections, "
                   "[observers], [diagnosis], [control] (keys: `robofdc config`)")
    add_robot_flag(p)
    p.add_argument("--control-campaign", type=Path, metavar="DIR",
                   help="a finished control campaign's directory (robofdc campaign with "
                   "[campaign] kind = \"control\"): the report shows its order table and "
                   "figure (it is not run here)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from robofdc.experiments.reproduce import reproduce, scale_plan
    from robofdc.report import summary_table

    scale_plan(args.scale)  # refuse a bad scale before any work
    metrics = reproduce(args.out, scale=args.scale, seed=args.seed, config=args.config,
                        progress=not args.no_progress,
                        overrides={"robot": robot_overrides(args), "model": model_overrides(args)},
                        control_campaign=args.control_campaign)
    print(summary_table(metrics))
    print(f"report: {metrics['report_path']}")
    failed = [n for n, s in metrics["stages"].items() if s.get("status") == "failed"]
    return 1 if failed else 0
